#pragma once

// The reward server of a relabel run (`tevir-bag relabel`, and `--cell` for rosbag2 cell
// recordings): a tevir-server of its own on a private loopback domain, or the running one.

#include <memory>
#include <string>
#include <vector>

#include "clients/child_peer.h"
#include "idl/dds_config.h"

namespace tevir::bag {

struct RelabelServerOptions {
  /// With `connect` false, a tevir-server is started with `config` (and `bundle`, if set) on a
  /// private loopback domain and stopped with this object; with `connect`, the running server
  /// on `dds` is used.
  std::string config;
  std::string bundle;
  bool connect = false;
  dds::DdsConfig dds;
  std::string server_bin;  ///< tevir-server to start; empty: the one beside this executable
  std::string log_dir;     ///< where the child's logs go (tevir-server.log, -1.log, ...)
};

class RelabelServer {
 public:
  /// Picks the domain; starts nothing yet.
  explicit RelabelServer(const RelabelServerOptions& options);
  ~RelabelServer();
  RelabelServer(const RelabelServer&) = delete;
  RelabelServer& operator=(const RelabelServer&) = delete;

  /// The domain to join: the private one, or options.dds when connecting.
  const dds::DdsConfig& dds() const { return dds_; }
  /// Starts the child server (unless connecting), its logs in options.log_dir. Throws
  /// std::runtime_error if it cannot start.
  void Launch();
  /// Starts the child again if it exited (ClosedLoop's while_waiting); throws
  /// std::runtime_error with the end of its log after 4 starts.
  void RestartIfExited();

 private:
  void Start();
  std::vector<std::string> args_;
  std::string log_dir_;
  dds::DdsConfig dds_;
  std::unique_ptr<clients::ChildPeer> child_;
  int starts_ = 0;
};

/// The source prefix of a relabel run's lanes, unique on a shared domain:
/// "<kind>-<host>-<pid>" (kind: "relabel", "relabel-cell").
std::string RelabelSourcePrefix(const std::string& kind);

}  // namespace tevir::bag
