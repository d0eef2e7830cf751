#pragma once

// `tevir-bag info` for a rosbag2 bag (a folder, a .db3 or an .mcap file).

#include <ostream>
#include <string>

#include "clients/bag/rosbag2/rosbag2_bag.h"

namespace tevir::bag::rosbag2 {

/// The QoS column of `info`: each publisher's QosSummary(), comma-separated; "-" for none.
std::string QosColumn(const std::vector<QosProfile>& profiles);

/// What `tevir-bag info` prints for a rosbag2 bag: storage (and MCAP profile), metadata
/// version, files, messages, start, duration and one line per topic (ROS name, type, count,
/// QoS summary).
std::string Rosbag2InfoText(const Rosbag2Reader& reader);

/// The same as a JSON document: {path, storage, mcap_profile, metadata_version, files,
/// messages, start_ns, end_ns, duration_s, topics: [{name, type, serialization_format, count,
/// qos: [{reliability, durability, history, depth}], qos_summary}]}.
std::string Rosbag2InfoJson(const Rosbag2Reader& reader);

/// Opens `path` as a rosbag2 bag and prints the text or JSON form to `out`. Throws BagError.
void PrintRosbag2Info(const std::string& path, bool json, std::ostream& out);

}  // namespace tevir::bag::rosbag2
