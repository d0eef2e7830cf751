#include "clients/rl/state_oracle.h"

#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "base/check.h"
#include "clients/rl/run_report.h"
#include "sim_bridge/sim_env.h"

namespace tevir::rl {
namespace {

// An in-process sim as the worker's environment: what the bridge would publish, every step
// "rewarded". `shift` moves the reported hand, to stand for a bridge that reset elsewhere.
class InProcessSim final : public Environment {
 public:
  explicit InProcessSim(const std::string& task, double shift = 0.0) : env_(task), shift_(shift) {}
  int state_dim() const override { return 11; }
  int action_dim() const override { return 4; }
  StepOutcome Reset(uint64_t seed) override {
    env_.Reset(seed);
    return Outcome(false);
  }
  StepOutcome Step(const std::vector<double>& a) override {
    const sim::StepResult r = env_.Step({a[0], a[1], a[2], a[3]});
    return Outcome(r.done);
  }
  std::vector<double> Expert() const {
    const std::array<double, 4> a = env_.ExpertAction();
    return {a[0], a[1], a[2], a[3]};
  }

 private:
  StepOutcome Outcome(bool last) const {
    StepOutcome o;
    o.state = env_.State();
    o.state[0] += shift_;
    o.last = last;
    o.success = env_.success();
    o.rewarded = true;
    return o;
  }
  sim::SimEnv env_;
  double shift_;
};

// Three key frames along x: the start, then the hand 10 and 20 cm further.
std::vector<std::vector<double>> ThreeFramePlan() {
  std::vector<std::vector<double>> plan(3, std::vector<double>(11, 0.0));
  plan[1][0] = 0.1;
  plan[2][0] = 0.2;
  return plan;
}

TEST(StateOracleTest, DistanceIsHandPlusObject) {
  std::vector<double> a(11, 0.0), b(11, 0.0);
  b[0] = 0.03;
  b[1] = 0.04;  // hand 5 cm away
  b[6] = 0.02;  // object 2 cm away
  EXPECT_NEAR(OracleDistance(a, b, true), 0.07, 1e-12);
  EXPECT_NEAR(OracleDistance(a, b, false), 0.05, 1e-12);
  EXPECT_THROW(OracleDistance(std::vector<double>(3, 0.0), b, true), InvalidArgument);
}

// The key frames are the expert's own states: frame 0 is the reset, the last the first success.
TEST(StateOracleTest, KeyStatesRunFromTheResetToTheExpertsFirstSuccess) {
  sim::SimEnv env("drawer-open");
  const std::vector<std::vector<double>> plan = ExpertKeyStates(&env, 1000, 8);
  ASSERT_EQ(plan.size(), 8u);
  EXPECT_TRUE(env.success()) << "the expert should open the drawer on seed 1000";
  const int t_success = env.step();
  env.Reset(1000);
  EXPECT_EQ(plan.front(), env.State());
  // The drawer (the object) moves between the first and the last frame; the hand moves early.
  EXPECT_GT(OracleDistance(plan.front(), plan.back(), true) -
                OracleDistance(plan.front(), plan.back(), false),
            0.05);
  EXPECT_GT(OracleDistance(plan[0], plan[1], false), 0.02);
  EXPECT_GT(t_success, 10);
}

// Following the expert unlocks every frame and earns the final-frame term; a hand held at the
// start unlocks frame 1 only (frame 0 is reached at once) and never earns it, while r_dist
// pays it ~1 a step: the equations' own incentive, which the agents meet in docs/rl.md.
TEST(StateOracleTest, TheExpertUnlocksThePlanAndAHeldHandDoesNot) {
  StateOracleOptions options;
  for (bool follow : {true, false}) {
    auto inner = std::make_unique<InProcessSim>("drawer-open");
    InProcessSim* sim = inner.get();
    StateOracleEnvironment env(std::move(inner), "drawer-open", 150, options);
    env.Reset(1000);
    int final_hits = 0;
    uint32_t m = 0, m_next = 1;
    double return_sum = 0.0;
    for (int t = 1; t <= 150; ++t) {
      const std::vector<double> a = follow ? sim->Expert() : std::vector<double>{0, 0, 0, -1};
      const StepOutcome o = env.Step(a);
      ASSERT_GE(o.parts.oracle_m, 1u);
      // The pointer after a step's update is the one the next step is scored with.
      ASSERT_EQ(o.parts.oracle_m, m_next) << "step " << t;
      ASSERT_GE(o.parts.oracle_m_next, o.parts.oracle_m);
      m_next = o.parts.oracle_m_next;
      EXPECT_EQ(FeaturePointer(o.parts), m_next);  // the progress feature shows it
      m = o.parts.oracle_m;
      final_hits += o.success ? 1 : 0;
      return_sum += o.parts.oracle;
    }
    if (follow) {
      EXPECT_EQ(m, 8u);
      EXPECT_GT(final_hits, 0);
      EXPECT_GT(return_sum / 150, 1.0 + 0.125 * 4) << "the expert earns r_prog";
    } else {
      EXPECT_LE(m, 2u);
      EXPECT_EQ(final_hits, 0);
      EXPECT_NEAR(return_sum / 150, 1.0, 0.02) << "a held hand: r_dist about 1, h* 0";
    }
  }
}

// Step-level equations on a hand-made plan: h*, r_dist, the final-frame test, the pointer.
TEST(StateOracleTest, EquationsOnAHandMadePlan) {
  StateOracleOptions o;
  o.horizon = 3;
  o.alpha = 0.5;
  const std::vector<std::vector<double>> plan = ThreeFramePlan();
  StateOracleReward r(plan, o);
  std::vector<double> s(11, 0.0);
  StateOracleReward::Step a = r.Score(s);  // at frame 0: M 1 → 2
  EXPECT_EQ(a.m, 1);
  EXPECT_EQ(a.h_star, 0);
  EXPECT_NEAR(a.dist, 1.0, 1e-12);
  EXPECT_NEAR(a.prog, 0.0, 1e-12);
  s[0] = 0.1;  // at frame 1: h* 1, M 2 → 3
  a = r.Score(s);
  EXPECT_EQ(a.m, 2);
  EXPECT_EQ(a.h_star, 1);
  EXPECT_NEAR(a.prog, 0.5, 1e-12);
  s[0] = 0.2;  // at the last frame: the success term pays
  a = r.Score(s);
  EXPECT_EQ(a.m, 3);
  EXPECT_EQ(a.h_star, 2);
  EXPECT_NEAR(a.prog, 1.0 + 1.0, 1e-12);
  EXPECT_NEAR(a.total, 3.0, 1e-12);
  s[0] = 0.16;  // 4 cm from the last frame, inside θ's 5 cm: it still pays
  EXPECT_NEAR(r.Score(s).prog, 2.0, 1e-12);
  s[0] = 0.14;  // 6 cm: h* 1 (nearer frame 1), no success term
  a = r.Score(s);
  EXPECT_EQ(a.h_star, 1);
  EXPECT_NEAR(a.prog, 0.5, 1e-12);
  EXPECT_NEAR(a.dist, std::exp(-0.04 / 0.1), 1e-12);
}

// dist_to_farthest: r_dist measures the frame whose unlock comes next, h* and r_prog as before.
TEST(StateOracleTest, DistToFarthestMeasuresTheNextFrame) {
  StateOracleOptions o;
  o.horizon = 3;
  o.dist_to_farthest = true;
  const std::vector<std::vector<double>> plan = ThreeFramePlan();
  StateOracleReward r(plan, o);
  std::vector<double> s(11, 0.0);
  StateOracleReward::Step a = r.Score(s);  // M 1: the farthest frame is frame 0
  EXPECT_NEAR(a.dist, 1.0, 1e-12);
  a = r.Score(s);  // M 2: at frame 0 still, r_dist now against frame 1 (10 cm)
  EXPECT_EQ(a.m, 2);
  EXPECT_EQ(a.h_star, 0);
  EXPECT_NEAR(a.dist, std::exp(-1.0), 1e-12);
  EXPECT_NEAR(a.prog, 0.0, 1e-12);
}

// Without r_dist (the no-dist ablation) a step pays r_prog alone; the pointer is unchanged.
TEST(StateOracleTest, NoDistPaysProgressAlone) {
  StateOracleOptions o;
  o.horizon = 3;
  o.alpha = 0.5;
  o.dist = false;
  const std::vector<std::vector<double>> plan = ThreeFramePlan();
  StateOracleReward r(plan, o);
  std::vector<double> s(11, 0.0);
  EXPECT_NEAR(r.Score(s).total, 0.0, 1e-12);  // at the start: nothing
  s[0] = 0.1;
  const StateOracleReward::Step a = r.Score(s);
  EXPECT_NEAR(a.dist, 1.0, 1e-12);  // reported, not paid
  EXPECT_NEAR(a.total, 0.5, 1e-12);
  EXPECT_EQ(r.m(), 3);
}

// final_object: the final-frame test asks for the object near the last key state's object,
// wherever the hand is; the hand at the last key state with the object elsewhere fails it.
TEST(StateOracleTest, FinalObjectTestsTheObjectAlone) {
  StateOracleOptions o;
  o.horizon = 3;
  o.alpha = 0.5;
  o.final_object = true;
  std::vector<std::vector<double>> plan = ThreeFramePlan();
  plan[2][4] = 0.3;  // the task moves the object 30 cm along x by the last frame
  StateOracleReward r(plan, o);
  std::vector<double> s(11, 0.0);
  s[0] = 0.2;  // the hand at the last frame's hand, the object not moved
  StateOracleReward::Step a = r.Score(s);
  EXPECT_FALSE(a.final);
  EXPECT_NEAR(a.prog, 0.0, 1e-12);
  s[0] = 0.0;  // the hand back at the start, the object 4 cm from its goal: the test passes
  s[4] = 0.26;
  a = r.Score(s);
  EXPECT_TRUE(a.final);
  EXPECT_NEAR(a.prog, 1.0, 1e-12);  // h* 0 (the start is the nearest unlocked frame)
  s[4] = 0.24;                      // 6 cm: outside reach_m
  EXPECT_FALSE(r.Score(s).final);
  // W weights the final-frame term: α·h* + W·1[final].
  StateOracleOptions w = o;
  w.final_weight = 4.0;
  StateOracleReward rw(plan, w);
  s[4] = 0.3;
  EXPECT_NEAR(rw.Score(s).prog, 4.0, 1e-12);
  // The default test on the same plan: σ over hand and object, hand 20 cm off, fails.
  StateOracleOptions d = o;
  d.final_object = false;
  StateOracleReward rd(plan, d);
  s[4] = 0.3;
  EXPECT_FALSE(rd.Score(s).final);
}

// A fractional tolerance scales the object test with the object's travel in the plan.
TEST(StateOracleTest, FinalFractionScalesTheObjectTestWithItsTravel) {
  StateOracleOptions o;
  o.horizon = 3;
  o.final_object = true;
  o.final_fraction = 0.25;
  std::vector<std::vector<double>> plan = ThreeFramePlan();
  plan[2][4] = 0.08;  // the object travels 8 cm: tolerance 2 cm (reach_m is 5 cm)
  StateOracleReward r(plan, o);
  std::vector<double> s(11, 0.0);
  s[4] = 0.05;  // 3 cm short: inside reach_m, outside a quarter of the travel
  EXPECT_FALSE(r.Score(s).final);
  s[4] = 0.065;  // 1.5 cm short
  EXPECT_TRUE(r.Score(s).final);
  o.final_fraction = 0.0;  // reach_m again
  StateOracleReward fixed(plan, o);
  s[4] = 0.05;
  EXPECT_TRUE(fixed.Score(s).final);
}

// The paper's pointer unlocks only through ŝ_{M−1}; with skip, reaching a later frame (within
// M−1+skip) moves M past the frames between.
TEST(StateOracleTest, SkipLetsThePointerPassFrames) {
  StateOracleOptions o;
  o.horizon = 5;
  std::vector<std::vector<double>> plan(5, std::vector<double>(11, 0.0));
  for (int h = 0; h < 5; ++h) plan[static_cast<size_t>(h)][0] = 0.1 * h;
  std::vector<double> start(11, 0.0), at3(11, 0.0);
  at3[0] = 0.3;
  StateOracleReward paper(plan, o);
  paper.Score(start);  // M 1 → 2
  EXPECT_EQ(paper.m(), 2);
  paper.Score(at3);  // ŝ_1 not reached: M stays
  EXPECT_EQ(paper.m(), 2);
  o.skip = 1;  // ŝ_1 or ŝ_2: frame 3 is still out of reach
  StateOracleReward one(plan, o);
  one.Score(start);
  one.Score(at3);
  EXPECT_EQ(one.m(), 2);
  o.skip = 2;  // ŝ_1 … ŝ_3: reaching ŝ_3 sets M = 5
  StateOracleReward two(plan, o);
  two.Score(start);
  const StateOracleReward::Step a = two.Score(at3);
  EXPECT_EQ(a.m, 2);  // M before the step's update
  EXPECT_EQ(two.m(), 5);
  EXPECT_EQ(two.Score(at3).h_star, 3);
  o.skip = -1;
  EXPECT_THROW(StateOracleReward(plan, o), InvalidArgument);
}

// With r_prog from the pointer the step that reaches a frame is paid for it, and with r_dist at
// ŝ_{M−1} and α ≥ θ no unlock lowers the reward, even where the paper's h* switched earlier.
TEST(StateOracleTest, ProgressFromThePointerPaysEachUnlock) {
  StateOracleOptions o;
  o.horizon = 3;
  o.alpha = 0.6;
  o.dist_to_farthest = true;
  o.object = false;
  std::vector<std::vector<double>> plan = ThreeFramePlan();
  plan[1][0] = 0.2;  // ŝ_1 20 cm on, ŝ_2 30 cm beyond it
  plan[2][0] = 0.5;
  std::vector<double> near1(11, 0.0), past1(11, 0.0);
  near1[0] = 0.13;  // 7 cm short of ŝ_1: nearer it than ŝ_0 (h* 1), outside reach
  past1[0] = 0.2;   // at ŝ_1
  StateOracleReward paper(plan, o);
  paper.Score(std::vector<double>(11, 0.0));       // M 1 → 2
  const double before = paper.Score(near1).total;  // h* 1 already: 0.6 + σ(7 cm)
  paper.Score(past1);                              // unlocks ŝ_1: M 3
  const double after = paper.Score(past1).total;   // h* 1, r_dist now σ to ŝ_2 (30 cm)
  EXPECT_NEAR(before, 0.6 + std::exp(-0.7), 1e-9);
  EXPECT_NEAR(after, 0.6 + std::exp(-3.0), 1e-9);
  EXPECT_LT(after, before);  // the paper's h*: the unlock lowers r_t
  o.progress_from_pointer = true;
  StateOracleReward pointer(plan, o);
  EXPECT_NEAR(pointer.Score(std::vector<double>(11, 0.0)).prog, 0.6, 1e-12);  // M_{t+1} 2
  EXPECT_NEAR(pointer.Score(near1).total, 0.6 + std::exp(-0.7), 1e-9);
  const StateOracleReward::Step reach = pointer.Score(past1);  // M_{t+1} 3: paid this step
  EXPECT_NEAR(reach.prog, 1.2, 1e-12);
  EXPECT_NEAR(reach.dist, 1.0, 1e-12);  // still against ŝ_{M_t−1} = ŝ_1
  const double later = pointer.Score(past1).total;
  EXPECT_NEAR(later, 1.2 + std::exp(-3.0), 1e-9);
  EXPECT_GT(later, 0.6 + std::exp(-0.7));  // above the pose short of the unlock
}

// A bridge whose reset differs from the in-process sim's would give the episode another
// episode's plan: refused at Reset.
TEST(StateOracleTest, RefusesAnEnvironmentThatResetsElsewhere) {
  StateOracleEnvironment env(std::make_unique<InProcessSim>("drawer-open", 0.01), "drawer-open",
                             150, StateOracleOptions{});
  EXPECT_THROW(env.Reset(1000), InvalidArgument);
  EXPECT_THROW(StateOracleEnvironment(std::make_unique<InProcessSim>("drawer-open"), "no-such-task",
                                      150, StateOracleOptions{}),
               InvalidArgument);
}

// A state-oracle run's report names the oracle's settings, so its figures can be read.
TEST(StateOracleTest, TheRunReportNamesTheOraclesSettings) {
  const std::filesystem::path out =
      std::filesystem::temp_directory_path() / "tevir_state_oracle_report";
  std::filesystem::remove_all(out);
  std::filesystem::create_directories(out);
  RlConfig c;
  c.mode = RewardMode::kStateOracle;
  c.oracle_length_m = 0.5;
  c.oracle_dist_to = "farthest";
  c.oracle_dist = false;
  c.oracle_final = "object";
  c.oracle_final_weight = 4.8;
  c.oracle_final_fraction = 0.25;
  c.oracle_skip = 7;
  c.oracle_progress_from = "pointer";
  EvalRow row;
  row.episodes = 10;
  WriteRunReport(out.string(), c, {row});
  std::ifstream in(out / "report.md");
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_NE(text.str().find("exp(−d / 0.5 m)"), std::string::npos) << text.str();
  EXPECT_NE(
      text.str().find(
          "ŝ_{M−1}, not paid (no-dist), the final-frame test on the object "
          "alone within 0.25 of the object's travel in the plan, the "
          "final-frame term weighted 4.8, the pointer passing up to 7 frames, r_prog from the "
          "pointer (α·(M_{t+1} − 1))"),
      std::string::npos)
      << text.str();
  c.task = "drawer-open";
  EXPECT_NO_THROW(c.Validate());
  c.oracle_final = "state";  // a fractional tolerance belongs to the object test
  EXPECT_THROW(c.Validate(), InvalidArgument);
  c.oracle_final_fraction = 0.0;
  c.oracle_skip = -1;
  EXPECT_THROW(c.Validate(), InvalidArgument);
  c.oracle_skip = 0;
  c.oracle_progress_from = "h*";
  EXPECT_THROW(c.Validate(), InvalidArgument);
  c.oracle_progress_from = "argmax";
  c.oracle_final = "hand";
  EXPECT_THROW(c.Validate(), InvalidArgument);
  std::filesystem::remove_all(out);
}

}  // namespace
}  // namespace tevir::rl
