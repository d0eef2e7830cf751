#include "sim_bridge/sim_env.h"

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "base/check.h"
#include "sim_bridge/mujoco_error.h"
#include "sim_bridge/tasks/task.h"

namespace tevir::sim {
namespace {

using Action = std::array<double, 4>;

std::vector<double> QposOf(const SimEnv& env) {
  const mjModel* m = env.model();
  const mjData* d = env.data();
  return std::vector<double>(d->qpos, d->qpos + m->nq);
}

std::vector<double> QvelOf(const SimEnv& env) {
  const mjModel* m = env.model();
  const mjData* d = env.data();
  return std::vector<double>(d->qvel, d->qvel + m->nv);
}

// Fails the calling test if MuJoCo warned, globally or in this env's data.
void ExpectNoWarnings(const SimEnv& env) {
  EXPECT_EQ(MujocoWarningCount(), 0) << LastMujocoWarning();
  for (int i = 0; i < mjNWARNING; ++i) {
    EXPECT_EQ(env.data()->warning[i].number, 0) << env.task_name() << ": warning " << i;
  }
}

// Runs one episode with uniform random actions; returns whether it ever succeeded.
bool RandomEpisode(SimEnv& env, uint64_t seed) {
  env.Reset(seed);
  std::mt19937_64 rng(seed + 1000);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  while (!env.done()) env.Step({u(rng), u(rng), u(rng), u(rng)});
  return env.ever_success();
}

// The eleven single-scene tasks come in the paper's order, each with its instruction.
TEST(SimEnvTest, TaskNamesAndInstructions) {
  const std::vector<std::string> expected = {
      "button-press-topdown", "button-press", "coffee-button",     "door-close",   "door-open",
      "drawer-close",         "drawer-open",  "handle-press-side", "handle-press", "window-close",
      "window-open"};
  ASSERT_EQ(SingleSceneTaskNames(), expected);
  ASSERT_EQ(ParseTaskList("single"), expected);
  const std::vector<std::string> texts = {"Press a button from the top.",
                                          "Press a button.",
                                          "Push a button on the coffee machine.",
                                          "Close a door.",
                                          "Open a door.",
                                          "Close a drawer.",
                                          "Open a drawer.",
                                          "Press a handle down sideways.",
                                          "Press a handle down.",
                                          "Close a window.",
                                          "Open a window."};
  for (size_t i = 0; i < expected.size(); ++i) {
    SimEnv env(expected[i]);
    EXPECT_EQ(env.task_name(), expected[i]);
    EXPECT_EQ(env.text(), texts[i]);
  }
}

// The shared scenes: every task name lists after the eleven, names its scene and its skill, and
// speaks its skill's instruction; "all" holds both kinds.
TEST(SimEnvTest, SharedSceneTasksNameSceneAndSkill) {
  const std::vector<std::string> shared = {
      "desk-a-drawer-open", "desk-a-window-close", "desk-a-button-press-topdown",
      "desk-b-drawer-close", "desk-b-window-open", "desk-b-button-press"};
  ASSERT_EQ(SharedSceneTaskNames(), shared);
  ASSERT_EQ(ParseTaskList("shared"), shared);
  std::vector<std::string> all = SingleSceneTaskNames();
  all.insert(all.end(), shared.begin(), shared.end());
  EXPECT_EQ(TaskNames(), all);
  EXPECT_EQ(ParseTaskList("all"), all);
  EXPECT_EQ(SceneTasks("desk-a"), (std::vector<std::string>(shared.begin(), shared.begin() + 3)));
  EXPECT_EQ(SceneTasks("desk-b"), (std::vector<std::string>(shared.begin() + 3, shared.end())));
  EXPECT_TRUE(SceneTasks("desk-z").empty());
  for (const std::string& name : shared) {
    SCOPED_TRACE(name);
    const std::string skill = TaskSkill(name);
    EXPECT_EQ(name, SharedSceneOf(name) + "-" + skill);
    EXPECT_EQ(SimEnv(name).text(), SimEnv(skill).text());
  }
  EXPECT_EQ(TaskSkill("drawer-open"), "drawer-open");
  EXPECT_EQ(SharedSceneOf("drawer-open"), "");
}

// In a shared scene the first frame does not name the task: for one seed, every task of the
// scene resets the same bodies to the same places and the same joint values, with the hand in
// the same spot; only the state's object point (the task's own object) differs.
TEST(SimEnvTest, SharedSceneTasksStartFromTheSameState) {
  for (const char* scene : {"desk-a", "desk-b"}) {
    const std::vector<std::string> tasks = SceneTasks(scene);
    ASSERT_EQ(tasks.size(), 3u);
    for (uint64_t seed : {3u, 1001u}) {
      SimEnv first(tasks[0]);
      first.Reset(seed);
      const mjModel* m0 = first.model();
      const std::vector<double> body_pos(m0->body_pos, m0->body_pos + 3 * m0->nbody);
      for (size_t i = 1; i < tasks.size(); ++i) {
        SCOPED_TRACE(tasks[i]);
        SimEnv env(tasks[i]);
        env.Reset(seed);
        const mjModel* m = env.model();
        ASSERT_EQ(m->nbody, m0->nbody);
        EXPECT_EQ(std::vector<double>(m->body_pos, m->body_pos + 3 * m->nbody), body_pos);
        EXPECT_EQ(QposOf(env), QposOf(first));
        const std::vector<double> a = first.State();
        const std::vector<double> b = env.State();
        for (int k = 0; k < 4; ++k) EXPECT_EQ(a[k], b[k]) << "hand/gripper " << k;
        EXPECT_NE(std::vector<double>(a.begin() + 4, a.begin() + 7),
                  std::vector<double>(b.begin() + 4, b.begin() + 7));
      }
    }
  }
}

// Unknown task names are caller errors, for the env and for the scene text.
TEST(SimEnvTest, UnknownTaskThrows) {
  EXPECT_THROW(SimEnv("no-such-task"), InvalidArgument);
  EXPECT_THROW(SimEnv::SceneXml("drawer-opne"), InvalidArgument);
  SimOptions bad;
  bad.action_repeat = 0;
  EXPECT_THROW(SimEnv("drawer-open", bad), InvalidArgument);
}

// Every scene loads with the fixed world: timestep, solver, cameras, hand, weld, buffer size.
TEST(SimEnvTest, ScenesHaveTheSharedWorld) {
  for (const std::string& name : TaskNames()) {
    SCOPED_TRACE(name);
    SimEnv env(name);
    const mjModel* m = env.model();
    EXPECT_EQ(m->opt.timestep, 0.0025);
    EXPECT_EQ(m->opt.solver, mjSOL_NEWTON);
    EXPECT_GE(m->vis.global.offwidth, 256);
    EXPECT_GE(m->vis.global.offheight, 256);
    for (const char* camera : {"left", "top", "close"}) {
      const int id = mj_name2id(m, mjOBJ_CAMERA, camera);
      ASSERT_GE(id, 0) << camera;
      // Camera y (image up) in world coordinates: column 1 of cam_xmat.
      const double* r = env.data()->cam_xmat + 9 * id;
      if (std::string(camera) == "top") {
        EXPECT_NEAR(r[4], 1.0, 1e-9);  // far edge of the table at the top of the image
        EXPECT_NEAR(r[8], 1.0, 1e-9);  // looking straight down
      } else {
        EXPECT_GT(r[7], 0.5) << camera << " is not upright";
      }
    }
    const int weld = mj_name2id(m, mjOBJ_EQUALITY, "mocap_weld");
    ASSERT_GE(weld, 0);
    const double identity[mjNEQDATA] = {0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1};
    for (int i = 0; i < mjNEQDATA; ++i) EXPECT_EQ(m->eq_data[weld * mjNEQDATA + i], identity[i]);
    EXPECT_NE(SimEnv::SceneXml(name).find("<camera name=\"close\""), std::string::npos);
    ExpectNoWarnings(env);
  }
}

// The same seed gives a bit-identical state, even after other episodes; another seed moves the
// object.
TEST(SimEnvTest, ResetIsDeterministicPerSeed) {
  for (const std::string& name : TaskNames()) {
    SCOPED_TRACE(name);
    SimEnv env(name);
    env.Reset(7);
    const std::vector<double> state = env.State();
    const std::vector<double> qpos = QposOf(env);
    EXPECT_EQ(env.step(), 0);
    EXPECT_EQ(env.seed(), 7u);
    for (int i = 0; i < 5; ++i) env.Step({0.5, -0.3, 0.2, 1.0});
    env.Reset(8);
    const std::vector<double> other = env.State();
    env.Reset(7);
    EXPECT_EQ(env.State(), state);
    EXPECT_EQ(QposOf(env), qpos);
    EXPECT_EQ(env.step(), 0);
    EXPECT_FALSE(env.ever_success());
    SimEnv fresh(name);
    fresh.Reset(7);
    EXPECT_EQ(fresh.State(), state);
    // State: object xyz at 4..6; the two seeds must place the object differently.
    const double moved = std::hypot(other[4] - state[4], other[5] - state[5], other[6] - state[6]);
    EXPECT_GT(moved, 1e-4);
    ExpectNoWarnings(env);
  }
}

// The reset state has the documented layout: 11 values, gripper open, hand at rest.
TEST(SimEnvTest, StateLayout) {
  SimEnv env("drawer-close");
  env.Reset(3);
  const std::vector<double> s = env.State();
  ASSERT_EQ(s.size(), 11u);
  EXPECT_NEAR(s[0], 0.0, 0.01);  // hand at (0, 0.6, 0.2)
  EXPECT_NEAR(s[1], 0.6, 0.01);
  EXPECT_NEAR(s[2], 0.2, 0.01);
  EXPECT_NEAR(s[3], 1.0, 1e-6);    // gripper open
  EXPECT_NEAR(s[7], -0.15, 1e-6);  // drawer pulled out 15 cm
  EXPECT_NEAR(s[10], 0.09, 1e-6);  // goal height
  EXPECT_FALSE(env.success());
}

// The scripted expert solves every task on three seeds within 150 steps, without warnings.
TEST(SimEnvTest, ExpertSucceedsOnEveryTask) {
  for (const std::string& name : TaskNames()) {
    SimEnv env(name);
    for (uint64_t seed : {0u, 1u, 2u}) {
      env.Reset(seed);
      while (!env.done() && !env.ever_success()) env.Step(env.ExpertAction());
      EXPECT_TRUE(env.ever_success()) << name << " seed " << seed;
      EXPECT_GT(env.first_success_step(), 0) << name;
      EXPECT_LE(env.first_success_step(), 150) << name;
      ExpectNoWarnings(env);
    }
  }
}

// Uniform random actions rarely solve a task: at most one of four seeded episodes per task.
TEST(SimEnvTest, RandomPolicyMostlyFails) {
  for (const std::string& name : TaskNames()) {
    SimEnv env(name);
    int successes = 0;
    for (uint64_t seed = 0; seed < 4; ++seed) successes += RandomEpisode(env, seed) ? 1 : 0;
    EXPECT_LE(successes, 1) << name;
    EXPECT_EQ(env.first_success_step() == -1, !env.ever_success()) << name;
    ExpectNoWarnings(env);
  }
}

// NaN and ±Inf in any component throw InvalidArgument and change nothing.
TEST(SimEnvTest, NonFiniteActionThrowsAndLeavesStateUnchanged) {
  SimEnv env("button-press");
  env.Reset(1);
  env.Step({0.2, 0.3, -0.1, 0.0});
  const std::vector<double> state = env.State();
  const std::vector<double> qpos = QposOf(env);
  const std::vector<double> qvel = QvelOf(env);
  const double time = env.data()->time;
  const double bad_values[] = {std::numeric_limits<double>::quiet_NaN(),
                               std::numeric_limits<double>::infinity(),
                               -std::numeric_limits<double>::infinity()};
  for (double bad : bad_values) {
    for (int i = 0; i < 4; ++i) {
      Action a = {0.1, 0.1, 0.1, 0.1};
      a[i] = bad;
      EXPECT_THROW(env.Step(a), InvalidArgument) << "component " << i;
    }
  }
  EXPECT_EQ(env.State(), state);
  EXPECT_EQ(QposOf(env), qpos);
  EXPECT_EQ(QvelOf(env), qvel);
  EXPECT_EQ(env.data()->time, time);
  EXPECT_EQ(env.step(), 1);
}

// Components beyond [-1, 1] act exactly like the bound, and the mocap moves 1 cm per unit.
TEST(SimEnvTest, OutOfRangeActionsAreClipped) {
  SimEnv big("window-open");
  SimEnv unit("window-open");
  big.Reset(5);
  unit.Reset(5);
  const double y0 = big.data()->mocap_pos[1];
  for (int i = 0; i < 3; ++i) {
    big.Step({7.0, 3.0, -2.5, 40.0});
    unit.Step({1.0, 1.0, -1.0, 1.0});
  }
  EXPECT_EQ(QposOf(big), QposOf(unit));
  EXPECT_EQ(big.State(), unit.State());
  EXPECT_NEAR(big.data()->mocap_pos[1] - y0, 0.03, 1e-12);
  // The hand box clips the mocap: z never goes below 0.05.
  for (int i = 0; i < 30; ++i) big.Step({0, 0, -1, 0});
  EXPECT_NEAR(big.data()->mocap_pos[2], 0.05, 1e-12);
  ExpectNoWarnings(big);
}

// Steps count agent steps, done() turns true at max_steps, action_repeat repeats the env step.
TEST(SimEnvTest, StepCountingAndActionRepeat) {
  SimOptions options;
  options.max_steps = 3;
  options.action_repeat = 2;
  SimEnv env("door-open", options);
  env.Reset(0);
  const double x0 = env.data()->mocap_pos[0];
  StepResult r;
  for (int i = 0; i < 3; ++i) {
    EXPECT_FALSE(env.done());
    r = env.Step({1, 0, 0, 0});
  }
  EXPECT_TRUE(r.done);
  EXPECT_TRUE(env.done());
  EXPECT_EQ(env.step(), 3);
  EXPECT_NEAR(env.data()->mocap_pos[0] - x0, 0.06, 1e-12);  // 3 steps × 2 repeats × 1 cm
}

}  // namespace
}  // namespace tevir::sim
