#include "clients/rl/sac_agent.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "base/check.h"
#include "clients/rl/trainer.h"
#include "tests/clients/rl/point_mass.h"

namespace tevir::rl {
namespace {

namespace fs = std::filesystem;

using testing::TempDir;

// A small SAC config for the point mass: small networks, a short budget.
RlConfig PointMassConfig() {
  RlConfig c;
  c.task = "point-mass";
  c.mode = RewardMode::kShaped;
  c.env_steps = 6000;
  c.envs = 2;
  c.max_episode_steps = 30;
  c.random_steps = 600;
  c.utd = 1.0;
  c.batch_size = 64;
  c.eval_every = 3000;
  c.eval_episodes = 20;
  c.checkpoint_every = 3000;
  c.seed = 3;
  c.sac.hidden = 64;
  c.sac.gamma = 0.9;
  return c;
}

// SAC learns the point mass from its dense reward alone: after 6000 env steps the
// deterministic actor reaches the goal on at least 80% of the held-out seeds, from under 20%.
TEST(SacAgentTest, SolvesThePointMassWithinItsBudget) {
  const fs::path out = TempDir("tevir_sac_point_mass");
  Trainer trainer(PointMassConfig(), out.string(), nullptr);
  const RunSummary s =
      trainer.Run([](int) { return std::make_unique<testing::PointMass>(30); }, false, nullptr);
  ASSERT_TRUE(s.finished);
  ASSERT_EQ(s.evals.size(), 3u);  // at 0, 3000 and 6000 env steps
  EXPECT_LT(s.evals.front().success_rate, 0.2);
  EXPECT_GE(s.evals.back().success_rate, 0.8) << "final success " << s.evals.back().success_rate;
  EXPECT_EQ(s.env_steps, 6000);
  EXPECT_EQ(s.updates, 5400);  // utd 1 after the 600 random steps
  EXPECT_TRUE(fs::exists(out / "curves.png"));
  EXPECT_TRUE(fs::exists(out / "report.md"));
  fs::remove_all(out);
}

// A saved agent loads into a fresh one with the same actor (the same deterministic action);
// a checkpoint of other sizes is refused with a message.
TEST(SacAgentTest, SaveLoadKeepsTheActorAndRefusesOtherSizes) {
  const fs::path dir = TempDir("tevir_sac_save");
  fs::create_directories(dir);
  SacConfig c;
  c.hidden = 16;
  SacAgent a(c, 3, 2);
  Batch b;
  b.size = 8;
  b.state.assign(24, 0.5f);
  b.next_state.assign(24, 0.25f);
  b.action.assign(16, 0.1f);
  b.reward.assign(8, 1.0f);
  b.discount.assign(8, 1.0f);
  for (int i = 0; i < 5; ++i) a.Update(b);
  a.Save((dir / "a.pt").string());
  SacConfig c2 = c;
  c2.seed = 99;  // other initial weights, overwritten by Load
  SacAgent loaded(c2, 3, 2);
  loaded.Load((dir / "a.pt").string());
  EXPECT_EQ(loaded.updates(), 5);
  EXPECT_DOUBLE_EQ(loaded.alpha(), a.alpha());
  std::mt19937_64 rng(1);
  EXPECT_EQ(a.Snapshot().Act({0.1, 0.2, 0.3}, true, rng),
            loaded.Snapshot().Act({0.1, 0.2, 0.3}, true, rng));
  SacAgent other(c, 4, 2);
  EXPECT_THROW(other.Load((dir / "a.pt").string()), InvalidArgument);
  EXPECT_THROW(other.Load((dir / "missing.pt").string()), InvalidArgument);
  fs::remove_all(dir);
}

// The acting copy computes what the learner's actor would: actions are in (-1, 1), the
// deterministic one is repeatable, and a wrong state size is refused.
TEST(SacAgentTest, SnapshotActsWithinBounds) {
  SacConfig c;
  c.hidden = 8;
  SacAgent a(c, 2, 3);
  const PolicySnapshot p = a.Snapshot();
  std::mt19937_64 rng(7);
  for (int i = 0; i < 50; ++i) {
    for (double v : p.Act({i * 0.1, -1.0}, false, rng)) {
      EXPECT_GT(v, -1.0);
      EXPECT_LT(v, 1.0);
    }
  }
  EXPECT_EQ(p.Act({0.3, 0.3}, true, rng), p.Act({0.3, 0.3}, true, rng));
  EXPECT_THROW(p.Act({0.3}, true, rng), InvalidArgument);
}

}  // namespace
}  // namespace tevir::rl
