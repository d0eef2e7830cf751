#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "idl/dds_config.h"

namespace tevir::bag {

struct RecordOptions {
  dds::DdsConfig dds;
  std::string out;                  ///< bag file to create
  std::vector<std::string> topics;  ///< short names ("task", ...); empty: all
  double commit_s = 0.1;            ///< transaction length: a crash loses at most this much
  double report_s = 2.0;            ///< progress report period (0: none)
  double duration_s = 0.0;          ///< stop after this long (0: until Stop)
};

/// Samples recorded per topic (short name).
using RecordCounts = std::map<std::string, int64_t>;

/// Subscribes to the chosen topics (reliable, KEEP_ALL, each with its topic's QoS, so durable
/// Task samples published before the start are recorded too) and stores every sample's CDR
/// bytes with its receive and source timestamps and key. Run() records on the calling thread
/// until Stop() or duration_s; `report` receives running counts every report_s.
class Recorder {
 public:
  explicit Recorder(RecordOptions options);
  RecordCounts Run(const std::function<void(const RecordCounts&, double seconds)>& report = {});
  void Stop() { stop_ = true; }

 private:
  RecordOptions options_;
  std::atomic<bool> stop_{false};
};

/// The IDL text of the protocol (stored in each bag's message_definitions).
const char* ProtocolIdl();

}  // namespace tevir::bag
