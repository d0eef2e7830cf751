#pragma once

// Test support: waiting for a tevir-server's heartbeat (ServerStatus).
//
// A test's reader matching the server's Reward writer does not mean the server has matched the
// test's Reward reader yet (discovery is not symmetric), and a Reward written before that is
// lost. A heartbeat that reached a Status reader made after the Reward reader means the server
// has matched both: it is what a client waits for (docs/clients.md).
// RewardClient::WaitForServer does this for a client's own readers; the tests that drive the
// raw topics with readers of their own need it for theirs.

#include <chrono>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "idl/dds.h"

namespace tevir::testing {

/// Takes from `status` until at least one ServerStatus arrives or `timeout` passes; returns the
/// samples taken (empty: no heartbeat in time).
inline std::vector<msg::ServerStatus> WaitForHeartbeat(dds::Reader<msg::ServerStatus>& status,
                                                       std::chrono::milliseconds timeout) {
  std::vector<msg::ServerStatus> beats;
  const auto until = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    status.Take(&beats);
    if (!beats.empty() || std::chrono::steady_clock::now() >= until) return beats;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

/// Takes from `status` until heartbeats from `servers` different server_ids have arrived or
/// `timeout` passes; true if they did. For tests that start several servers (shards).
inline bool WaitForServers(dds::Reader<msg::ServerStatus>& status, size_t servers,
                           std::chrono::milliseconds timeout) {
  std::set<std::string> seen;
  const auto until = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    std::vector<msg::ServerStatus> beats;
    status.Take(&beats);
    for (const msg::ServerStatus& b : beats) seen.insert(b.server_id);
    if (seen.size() >= servers) return true;
    if (std::chrono::steady_clock::now() >= until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

}  // namespace tevir::testing
