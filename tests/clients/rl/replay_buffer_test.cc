#include "clients/rl/replay_buffer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <set>

#include "base/check.h"

namespace tevir::rl {
namespace {

// A full buffer overwrites its oldest rows; samples only hold rows that are in it, with the
// reward scaled at sampling time.
TEST(ReplayBufferTest, RingOverwritesOldestAndScalesOnSampling) {
  ReplayBuffer b(3, 1, 1);
  for (int i = 0; i < 5; ++i) b.Add({double(i)}, {0.5}, double(i), {double(i) + 1}, 1.0);
  EXPECT_EQ(b.size(), 3);
  std::mt19937_64 rng(1);
  const Batch batch = b.Sample(200, 2.0, rng);
  std::set<float> states(batch.state.begin(), batch.state.end());
  EXPECT_EQ(states, (std::set<float>{2, 3, 4}));
  for (int i = 0; i < batch.size; ++i) {
    EXPECT_FLOAT_EQ(batch.reward[i], 2.0f * batch.state[i]);
    EXPECT_FLOAT_EQ(batch.next_state[i], batch.state[i] + 1);
  }
}

// Non-finite values and wrong sizes are refused; nothing is stored.
TEST(ReplayBufferTest, RefusesBadTransitions) {
  ReplayBuffer b(4, 2, 1);
  EXPECT_THROW(b.Add({0, 0}, {0}, std::nan(""), {0, 0}, 1), InvalidArgument);
  EXPECT_THROW(b.Add({0}, {0}, 0, {0, 0}, 1), InvalidArgument);
  EXPECT_THROW(b.Add({0, std::numeric_limits<double>::infinity()}, {0}, 0, {0, 0}, 1),
               InvalidArgument);
  EXPECT_EQ(b.size(), 0);
}

// Save and Load give the same rows (the same samples from the same RNG); a buffer of other
// dimensions is refused.
TEST(ReplayBufferTest, SaveLoadRoundTrip) {
  const std::string path = (std::filesystem::temp_directory_path() / "tevir_replay_test.bin");
  ReplayBuffer a(10, 2, 1);
  for (int i = 0; i < 7; ++i) a.Add({double(i), -double(i)}, {0.1 * i}, i * 0.5, {1, 2}, 1);
  a.Save(path);
  ReplayBuffer b(10, 2, 1);
  b.Load(path);
  EXPECT_EQ(b.size(), 7);
  std::mt19937_64 r1(5), r2(5);
  const Batch x = a.Sample(32, 1.0, r1), y = b.Sample(32, 1.0, r2);
  EXPECT_EQ(x.state, y.state);
  EXPECT_EQ(x.action, y.action);
  EXPECT_EQ(x.reward, y.reward);
  ReplayBuffer other(10, 3, 1);
  EXPECT_THROW(other.Load(path), InvalidArgument);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace tevir::rl
