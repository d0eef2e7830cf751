#include "idl/stop_signals.h"

#include <signal.h>

#include <atomic>
#include <chrono>
#include <thread>

#include <gtest/gtest.h>

namespace tevir {
namespace {

// SIGTERM reaches the stop function on the helper thread, and the process goes on.
TEST(StopSignalsTest, SignalCallsStop) {
  std::atomic<int> stops{0};
  {
    const StopSignals signals([&stops] { ++stops; });
    ASSERT_EQ(raise(SIGTERM), 0);
    for (int i = 0; i < 200 && stops == 0; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_EQ(stops, 1);
}

// Without a signal the object just ends (its thread is joined), and can be made again.
TEST(StopSignalsTest, EndsWithoutSignal) {
  std::atomic<int> stops{0};
  {
    const StopSignals signals([&stops] { ++stops; });
  }
  {
    const StopSignals again([&stops] { ++stops; });
  }
  EXPECT_EQ(stops, 0);
}

}  // namespace
}  // namespace tevir
