#pragma once

#include <functional>
#include <thread>

namespace tevir {

/// Turns SIGINT and SIGTERM into a call of `stop` on a thread of its own, for as long as the
/// object lives: the first signal calls `stop` (a peer then finishes its work and returns),
/// a second one exits the process at once (status 1). The signal handler only writes the
/// signal number to a pipe, which is async-signal-safe; libraries such as Cyclone start
/// threads before main, so masking signals would not keep them from a default handler.
/// One instance per process at a time. Throws std::runtime_error if the pipe cannot be made.
class StopSignals {
 public:
  explicit StopSignals(std::function<void()> stop);
  /// Restores the default handlers and joins the thread (whether or not a signal came).
  ~StopSignals();
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;

 private:
  std::thread thread_;
};

}  // namespace tevir
