#include "clients/rl/trainer.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "base/check.h"
#include "tests/clients/rl/point_mass.h"

namespace tevir::rl {
namespace {

namespace fs = std::filesystem;

using testing::TempDir;

RlConfig SmallConfig() {
  RlConfig c;
  c.task = "point-mass";
  c.mode = RewardMode::kShaped;
  c.env_steps = 1200;
  c.envs = 2;
  c.max_episode_steps = 20;
  c.random_steps = 200;
  c.utd = 1.0;
  c.batch_size = 32;
  c.eval_every = 400;
  c.eval_episodes = 4;
  c.checkpoint_every = 400;
  c.sac.hidden = 16;
  return c;
}

// A run stopped mid-way checkpoints; --resume goes on from there to the same totals a run
// without a stop has: every env step and update counted once, one metrics row per evaluation.
TEST(TrainerTest, StopCheckpointsAndResumeContinues) {
  const fs::path out = TempDir("tevir_trainer_resume");
  std::atomic<bool> stop{false};
  std::atomic<int64_t> countdown{500};  // steps over both environments before the stop
  {
    Trainer t(SmallConfig(), out.string(), nullptr);
    const RunSummary s = t.Run(
        [&](int) {
          return std::make_unique<testing::PointMass>(20, testing::PointMass::Faults{}, &countdown,
                                                      &stop);
        },
        false, &stop);
    EXPECT_FALSE(s.finished);
    EXPECT_GE(s.env_steps, 300);  // 500 steps minus the step-0 evaluation's 80
    EXPECT_LT(s.env_steps, 1200);
    EXPECT_TRUE(fs::exists(out / "checkpoint" / "state.json"));
    EXPECT_TRUE(fs::exists(out / "checkpoint" / "replay.bin"));
  }
  // A fresh run refuses the folder; resume takes it.
  {
    Trainer t(SmallConfig(), out.string(), nullptr);
    EXPECT_THROW(
        t.Run([](int) { return std::make_unique<testing::PointMass>(20); }, false, nullptr),
        InvalidArgument);
  }
  Trainer t(SmallConfig(), out.string(), nullptr);
  const RunSummary s =
      t.Run([](int) { return std::make_unique<testing::PointMass>(20); }, true, nullptr);
  EXPECT_TRUE(s.finished);
  EXPECT_EQ(s.env_steps, 1200);
  EXPECT_EQ(s.updates, 1000);  // utd 1 after 200 random steps
  const std::vector<EvalRow> rows = ReadMetrics((out / "metrics.jsonl").string());
  ASSERT_EQ(rows.size(), 4u);  // at 0, 400, 800, 1200
  for (size_t i = 1; i < rows.size(); ++i) EXPECT_GT(rows[i].env_steps, rows[i - 1].env_steps);
  EXPECT_EQ(rows.back().env_steps, 1200);
  // Another configuration's checkpoint is refused.
  RlConfig other = SmallConfig();
  other.seed = 9;
  Trainer t2(other, out.string(), nullptr);
  EXPECT_THROW(t2.Run([](int) { return std::make_unique<testing::PointMass>(20); }, true, nullptr),
               InvalidArgument);
  fs::remove_all(out);
}

// Rewards that never came are not learned from: each dropped step and each lost episode is
// counted, the lost episode ends there, and the run still reaches its budget.
TEST(TrainerTest, DroppedAndLostTransitionsAreCountedNotLearned) {
  const fs::path out = TempDir("tevir_trainer_drops");
  RlConfig c = SmallConfig();
  c.envs = 1;
  c.eval_episodes = 1;
  c.eval_every = 100000;
  testing::PointMass::Faults faults;
  faults.drop_steps = {23, 50, 51, 300};  // steps 1-20 are the step-0 evaluation
  faults.lose_steps = {105};  // the 5th step of an episode (20 steps each, plus eval steps)
  Trainer t(c, out.string(), nullptr);
  const RunSummary s =
      t.Run([&](int) { return std::make_unique<testing::PointMass>(20, faults); }, false, nullptr);
  ASSERT_TRUE(s.finished);
  // The lost episode's unused steps are made up by one more whole episode.
  EXPECT_GE(s.env_steps, 1200);
  EXPECT_LT(s.env_steps, 1220);
  EXPECT_EQ(s.dropped_by_status.at("BUSY"), 4);
  EXPECT_EQ(s.dropped_by_status.at("LOST"), 1);
  EXPECT_EQ(s.lost_episodes, 1);
  EXPECT_EQ(s.evals.back().dropped, 5);
  fs::remove_all(out);
}

// With eval_trace every evaluation writes one line per episode, in seed order, holding every
// step: the reset's state, then each action with the state and the Reward's components.
TEST(TrainerTest, EvalTraceHoldsEveryEvaluationStep) {
  const fs::path out = TempDir("tevir_trainer_trace");
  RlConfig c = SmallConfig();
  c.env_steps = 400;
  c.eval_trace = true;
  testing::PointMass::Faults faults;
  faults.drop_steps = {3};  // in the step-0 evaluation: traced as a step without a Reward
  c.envs = 1;
  Trainer t(c, out.string(), nullptr);
  const RunSummary s =
      t.Run([&](int) { return std::make_unique<testing::PointMass>(20, faults); }, false, nullptr);
  ASSERT_TRUE(s.finished);
  for (const char* name : {"eval-0.jsonl", "eval-400.jsonl"}) {
    std::ifstream in(out / "traces" / name);
    ASSERT_TRUE(in.good()) << name;
    std::string line;
    std::vector<nlohmann::json> episodes;
    while (std::getline(in, line)) episodes.push_back(nlohmann::json::parse(line));
    ASSERT_EQ(episodes.size(), 4u) << name;
    for (size_t i = 0; i < episodes.size(); ++i) {
      const nlohmann::json& e = episodes[i];
      EXPECT_EQ(e.at("seed").get<uint64_t>(), c.eval_first_seed + i);
      const nlohmann::json& steps = e.at("steps");
      ASSERT_EQ(steps.size(), 21u);  // the reset and 20 steps
      EXPECT_EQ(steps[0].at("state").size(), 4u);
      EXPECT_FALSE(steps[0].contains("action"));
      for (size_t k = 1; k < steps.size(); ++k) {
        EXPECT_EQ(steps[k].at("t").get<int>(), static_cast<int>(k));
        EXPECT_EQ(steps[k].at("action").size(), 2u);
        if (steps[k].at("rewarded").get<bool>()) {
          EXPECT_EQ(steps[k].at("m").get<int>(), 1);
          EXPECT_NEAR(steps[k].at("dist").get<double>(), steps[k].at("total").get<double>(), 1e-12);
        }
      }
    }
  }
  std::ifstream first(out / "traces" / "eval-0.jsonl");
  std::string line;
  std::getline(first, line);
  const nlohmann::json dropped = nlohmann::json::parse(line).at("steps")[3];
  EXPECT_FALSE(dropped.at("rewarded").get<bool>());
  EXPECT_EQ(dropped.at("status").get<std::string>(), "BUSY");
  fs::remove_all(out);
}

// With expert_steps, the training episodes that start before that many env steps act with the
// environment's expert and reach the goal; the later ones act as they would without it. An
// environment without an expert action stops the run with the reason.
TEST(TrainerTest, ExpertStepsActWithTheExpert) {
  RlConfig c = SmallConfig();
  c.envs = 1;
  c.env_steps = 200;
  c.random_steps = 200;  // no learning: expert episodes, then uniform actions
  c.eval_every = 100000;
  c.eval_episodes = 1;
  for (const int64_t expert_steps : {int64_t{0}, int64_t{100}}) {
    const fs::path out = TempDir("tevir_trainer_expert");
    c.expert_steps = expert_steps;
    testing::PointMass* env = nullptr;
    Trainer t(c, out.string(), nullptr);
    const RunSummary s = t.Run(
        [&](int) {
          auto e = std::make_unique<testing::PointMass>(20);
          env = e.get();
          return e;
        },
        false, nullptr);
    ASSERT_TRUE(s.finished);
    ASSERT_NE(env, nullptr);
    // Episodes start at env steps 0, 20, ..., 180: those before expert_steps are the expert's.
    EXPECT_EQ(env->expert_steps(), expert_steps) << expert_steps;
    // The expert reaches the goal within 14 of an episode's 20 steps; uniform actions rarely.
    if (expert_steps > 0) {
      EXPECT_GE(env->steps_at_goal(), 5 * 6);
    }
    fs::remove_all(out);
  }
  const fs::path out = TempDir("tevir_trainer_no_expert");
  c.expert_steps = 100;
  Trainer t(c, out.string(), nullptr);
  try {
    t.Run(
        [&](int) {
          auto e = std::make_unique<testing::PointMass>(20);
          e->DropExpert();
          return e;
        },
        false, nullptr);
    FAIL() << "a run with expert_steps on an environment without an expert went on";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("publishes no expert action"), std::string::npos)
        << e.what();
  }
  fs::remove_all(out);
  c.expert_steps = -1;
  EXPECT_THROW(c.Validate(), InvalidArgument);
}

// Bad settings are refused with the key's name.
TEST(TrainerTest, ConfigIsValidated) {
  RlConfig c = SmallConfig();
  c.utd = 0;
  try {
    c.Validate();
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("run.utd"), std::string::npos);
  }
  c = SmallConfig();
  c.eval_first_seed = 10;
  EXPECT_THROW(c.Validate(), InvalidArgument);
}

}  // namespace
}  // namespace tevir::rl
