#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "idl/dds_config.h"

namespace tevir::bag {

struct PlayOptions {
  dds::DdsConfig dds;
  std::string file;
  double rate = 1.0;                ///< time scale: 2 plays twice as fast; 0 as fast as possible
  double start_offset_s = 0.0;      ///< skip this much of the recording
  bool loop = false;                ///< start again at the end (until Stop)
  std::vector<std::string> topics;  ///< short names; empty: all recorded ones
  double wait_for_readers_s = 2.0;  ///< wait this long for a matched reader per topic first
  double linger_s = 1.0;            ///< keep the writers (and durable samples) this long at the end
};

/// Republishes a bag: each topic with the QoS it was recorded with (Task stays transient-local
/// for late joiners), each sample's bytes and source timestamp as recorded, at the recorded
/// pace scaled by the rate. Run() plays on the calling thread; Stop() from any thread.
class Player {
 public:
  explicit Player(PlayOptions options);
  /// Returns samples published per topic.
  std::map<std::string, int64_t> Run(
      const std::function<void(int64_t done, int64_t total)>& progress = {});
  void Stop() { stop_ = true; }

 private:
  PlayOptions options_;
  std::atomic<bool> stop_{false};
};

}  // namespace tevir::bag
