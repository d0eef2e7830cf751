#pragma once

// The `dds:` section of tevir's YAML configs (server, cell, ...), shared so that every config
// takes the same keys.

#include <filesystem>
#include <string>

#include <yaml-cpp/yaml.h>

#include "base/yaml_read.h"
#include "idl/dds_config.h"

namespace tevir::dds {

/// Reads `node` (a dds: section; nothing when absent) into `c`:
///   domain_id, interface, tag, topic_prefix, extra_xml,
///   security: {keystore: DIR, enclave: NAME}   (docs/security.md)
/// A relative keystore is taken from `base_dir` (the config file's folder). Throws
/// InvalidArgument for an unknown key or a bad value, naming `where`.
inline void ReadDdsConfig(const YAML::Node& node, const std::string& where,
                          const std::filesystem::path& base_dir, DdsConfig* c) {
  if (!node) return;
  CheckYamlKeys(node, {"domain_id", "interface", "tag", "topic_prefix", "extra_xml", "security"},
                where);
  ReadYaml(node, "domain_id", &c->domain_id, where);
  ReadYaml(node, "interface", &c->interface, where);
  ReadYaml(node, "tag", &c->tag, where);
  ReadYaml(node, "topic_prefix", &c->topic_prefix, where);
  ReadYaml(node, "extra_xml", &c->extra_xml, where);
  if (const YAML::Node sec = node["security"]) {
    const std::string sec_where = where + ".security";
    CheckYamlKeys(sec, {"keystore", "enclave"}, sec_where);
    ReadYaml(sec, "keystore", &c->keystore, sec_where);
    ReadYaml(sec, "enclave", &c->enclave, sec_where);
    if (!c->keystore.empty() && std::filesystem::path(c->keystore).is_relative()) {
      c->keystore = (base_dir / c->keystore).lexically_normal().string();
    }
    c->EnclaveDir();  // both or neither
  }
}

}  // namespace tevir::dds
