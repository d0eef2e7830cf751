#pragma once

// Small helpers shared by the bag tools (export, relabel).

#include <string>

#include "clients/bag/bag_file.h"
#include "idl/raw_topic.h"

namespace tevir::bag {

/// The bag topic of a tevir type (by type, whatever topic prefix the recording used), or null.
inline const BagTopic* FindBagTopic(const BagReader& reader, dds::TopicKind kind) {
  for (const dds::TopicInfo& info : dds::AllTopics()) {
    if (info.kind != kind) continue;
    for (const BagTopic& t : reader.topics()) {
      if (t.type == info.type_name) return &t;
    }
  }
  return nullptr;
}

/// `s` as one CSV field: in double quotes, inner quotes doubled.
inline std::string CsvQuote(const std::string& s) {
  std::string out = "\"";
  for (char c : s) out += (c == '"') ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

}  // namespace tevir::bag
