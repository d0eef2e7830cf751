#include "sim_bridge/tasks/shaped_reward.h"

#include <gtest/gtest.h>

#include <random>

#include "sim_bridge/sim_env.h"

namespace tevir::sim {
namespace {

// The tolerance is 1 inside its bound and 0.1 one margin beyond it (Meta-World's long tail).
TEST(ShapedRewardTest, ToleranceAndHamacherAtKnownPoints) {
  EXPECT_DOUBLE_EQ(Tolerance(0.01, 0.02, 0.5), 1.0);
  EXPECT_NEAR(Tolerance(0.52, 0.02, 0.5), 0.1, 1e-12);
  EXPECT_NEAR(Tolerance(0.27, 0.02, 0.5), 1.0 / (1.0 + 9.0 * 0.25), 1e-12);
  EXPECT_DOUBLE_EQ(Hamacher(1.0, 0.3), 0.3);
  EXPECT_DOUBLE_EQ(Hamacher(0.0, 0.0), 0.0);
  EXPECT_NEAR(Hamacher(0.5, 0.5), 0.25 / 0.75, 1e-12);
}

// Reach alone gives at most 2; the object at its goal with the hand on it gives 10; success
// gives 10 whatever the positions.
TEST(ShapedRewardTest, ReachThenProgressThenSuccess) {
  const ShapedStart start{{0, 0, 0.3}, {0.3, 0, 0}};
  const Vec3 goal{0.3, 0.2, 0};
  const double far = ShapedReward({0, 0, 0.3}, {0.3, 0, 0}, goal, start, false);
  const double reached = ShapedReward({0.3, 0, 0}, {0.3, 0, 0}, goal, start, false);
  const double half = ShapedReward({0.3, 0.1, 0}, {0.3, 0.1, 0}, goal, start, false);
  const double there = ShapedReward(goal, goal, goal, start, false);
  EXPECT_LT(far, reached);
  EXPECT_LT(reached, half);
  EXPECT_LT(half, there);
  EXPECT_NEAR(there, 10.0, 1e-12);
  EXPECT_NEAR(reached, 2.0 + 8.0 * Hamacher(1.0, Tolerance(0.2, 0.01, 0.2)), 1e-12);
  EXPECT_DOUBLE_EQ(ShapedReward({0, 0, 0}, {1, 1, 1}, goal, start, true), 10.0);
}

// On every task the scripted expert's shaped return is well above a random policy's, and the
// reward stays in [0, 10]: the reference reward of the RL study teaches the task.
TEST(ShapedRewardTest, ExpertOutscoresRandomOnEveryTask) {
  for (const std::string& task : TaskNames()) {
    SimEnv env(task);
    double expert = 0.0, random = 0.0;
    for (uint64_t seed : {1000u, 1001u}) {
      env.Reset(seed);
      while (!env.done()) {
        env.Step(env.ExpertAction());
        const double r = env.ShapedReward();
        ASSERT_GE(r, 0.0) << task;
        ASSERT_LE(r, 10.0) << task;
        expert += r;
      }
      env.Reset(seed);
      std::mt19937_64 rng(seed);
      std::uniform_real_distribution<double> u(-1.0, 1.0);
      while (!env.done()) {
        env.Step({u(rng), u(rng), u(rng), u(rng)});
        random += env.ShapedReward();
      }
    }
    EXPECT_GT(expert, 2.0 * random) << task << ": expert " << expert << ", random " << random;
  }
}

}  // namespace
}  // namespace tevir::sim
