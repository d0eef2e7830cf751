#pragma once

#include <set>
#include <string>

#include <yaml-cpp/yaml.h>

#include "base/check.h"

namespace tevir {

/// Rejects keys of `node` that are not in `known`, so a typo is an error, not a silent default.
/// `where` names the file and section for the message. Throws InvalidArgument.
inline void CheckYamlKeys(const YAML::Node& node, const std::set<std::string>& known,
                          const std::string& where) {
  TEVIR_THROW_UNLESS(node.IsMap(), where, " must be a mapping");
  for (const auto& kv : node) {
    const std::string key = kv.first.as<std::string>();
    TEVIR_THROW_UNLESS(known.count(key) > 0, "unknown key '", key, "' in ", where);
  }
}

/// Reads `node[key]` into `*out` when present (else leaves it); throws InvalidArgument naming
/// the key when the value has the wrong type.
template <typename T>
void ReadYaml(const YAML::Node& node, const char* key, T* out, const std::string& where) {
  if (!node[key]) return;
  try {
    *out = node[key].as<T>();
  } catch (const YAML::Exception& e) {
    TEVIR_THROW_UNLESS(false, "bad value for '", key, "' in ", where, ": ", e.what());
  }
}

}  // namespace tevir
