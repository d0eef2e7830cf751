#include "sim_bridge/evaluate.h"

#include <gtest/gtest.h>

#include "base/check.h"

namespace tevir::sim {
namespace {

// The expert succeeds where a random policy mostly does not; bad arguments are refused.
TEST(EvaluateTest, ExpertBeatsRandom) {
  const EvalResult expert = EvaluatePolicy("drawer-close", "expert", 3, 0);
  const EvalResult random = EvaluatePolicy("drawer-close", "random", 3, 0);
  EXPECT_EQ(expert.episodes, 3);
  EXPECT_DOUBLE_EQ(expert.success_rate, 1.0);
  EXPECT_GT(expert.mean_success_step, 0.0);
  EXPECT_LT(random.success_rate, expert.success_rate);
  EXPECT_THROW(EvaluatePolicy("drawer-close", "greedy", 1, 0), InvalidArgument);
  EXPECT_THROW(EvaluatePolicy("drawer-close", "expert", 0, 0), InvalidArgument);
}

}  // namespace
}  // namespace tevir::sim
