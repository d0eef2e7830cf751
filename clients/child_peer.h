#pragma once

#include <sys/types.h>

#include <chrono>
#include <optional>
#include <string>
#include <vector>

namespace tevir::clients {

/// A child process (a tevir-server or tevir-sim that a tool such as tevir-eval, tevir-rl or
/// `tevir-bag relabel` starts for itself), its output
/// in a log file. The child gets SIGTERM when this process dies, whatever the cause, so no peer
/// outlives the tool; Stop() (and the destructor) ends it with SIGTERM, then SIGKILL after
/// 5 s.
class ChildPeer {
 public:
  /// Starts `argv` (argv[0] a path). Throws std::runtime_error if it cannot be started.
  ChildPeer(std::vector<std::string> argv, std::string log_path);
  ~ChildPeer();
  ChildPeer(const ChildPeer&) = delete;
  ChildPeer& operator=(const ChildPeer&) = delete;

  /// True while the child runs (false once it exited, e.g. on a bad config).
  bool Running();
  /// SIGTERM, then SIGKILL if it still runs after `grace`.
  void Stop(std::chrono::seconds grace = std::chrono::seconds(5));
  /// The exit code once Running() has seen the child end (128 + N for a signal N).
  std::optional<int> exit_code() const { return exit_code_; }
  pid_t pid() const { return pid_; }
  const std::string& log_path() const { return log_path_; }
  /// The last lines of the log, for an error message.
  std::string LogTail(size_t max_bytes = 2000) const;

 private:
  void Reap(int status);

  pid_t pid_ = -1;
  std::optional<int> exit_code_;
  std::string log_path_;
};

/// The folder of the running executable (to find tevir-server and tevir-sim beside it).
std::string ExecutableDir();

}  // namespace tevir::clients
