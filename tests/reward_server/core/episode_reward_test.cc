#include "reward_server/core/episode_reward.h"

#include <cmath>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "base/check.h"

namespace tevir {
namespace {

Eigen::VectorXf V(float x, float y) { return (Eigen::VectorXf(2) << x, y).finished(); }

// The hand-computed fixture of docs/reward.md: views a (w=1) and b (w=3), H = 3.
std::vector<MultiViewLatent> FixturePlan() {
  return {{V(1, 0), V(1, 0)}, {V(0, 1), V(1, 0)}, {V(0, 1), V(0, 1)}};
}
ViewSet FixtureViews() { return ViewSet{{"a", "b"}, {1.0, 3.0}}; }
RewardParams FixtureParams(double theta = 0.7) {
  RewardParams p;
  p.theta = theta;
  p.alpha = 0.5;
  return p;
}

constexpr double kTol = 1e-6;
const double kInvSqrt2 = 1.0 / std::sqrt(2.0);

// Each step of the fixture matches the values computed by hand in docs/reward.md.
TEST(EpisodeRewardTest, MatchesHandComputedFixture) {
  EpisodeReward r(FixturePlan(), FixtureViews(), FixtureParams());

  RewardComponents c = r.Step({V(1, 0), V(1, 0)});
  EXPECT_EQ(c.m, 1);
  EXPECT_EQ(c.h_star, 0);
  EXPECT_NEAR(c.dist, 1.0, kTol);
  EXPECT_NEAR(c.prog, 0.0, kTol);
  EXPECT_NEAR(c.total, 1.0, kTol);
  EXPECT_EQ(r.m(), 2);

  // Frames 0 and 1 tie at (1/√2 + 3)/4; the lowest index wins.
  c = r.Step({V(1, 1), V(1, 0)});
  EXPECT_EQ(c.m, 2);
  EXPECT_EQ(c.h_star, 0);
  EXPECT_NEAR(c.dist, (kInvSqrt2 + 3.0) / 4.0, kTol);
  EXPECT_NEAR(c.final_similarity, kInvSqrt2 / 4.0, kTol);
  EXPECT_NEAR(c.prog, 0.0, kTol);
  EXPECT_EQ(r.m(), 3);

  c = r.Step({V(0, 1), V(0, 1)});
  EXPECT_EQ(c.m, 3);
  EXPECT_EQ(c.h_star, 2);
  EXPECT_NEAR(c.dist, 1.0, kTol);
  EXPECT_NEAR(c.prog, 0.5 * 2 + 1.0, kTol);
  EXPECT_NEAR(c.total, 3.0, kTol);
  EXPECT_EQ(r.m(), 3);  // never beyond H

  c = r.Step({V(1, 0), V(0, -1)});
  EXPECT_EQ(c.h_star, 0);
  EXPECT_NEAR(c.dist, 0.25, kTol);
  EXPECT_NEAR(c.final_similarity, -0.75, kTol);
  EXPECT_NEAR(c.total, 0.25, kTol);
}

// M stays put while the farthest unlocked frame is not reached (σ below θ).
TEST(EpisodeRewardTest, PointerWaitsBelowThreshold) {
  EpisodeReward r(FixturePlan(), FixtureViews(), FixtureParams(0.99));
  r.Step({V(1, 0), V(1, 0)});
  EXPECT_EQ(r.m(), 2);
  const RewardComponents c = r.Step({V(1, 1), V(1, 0)});  // σ to frame 1 is 0.927 < 0.99
  EXPECT_EQ(c.m, 2);
  EXPECT_EQ(r.m(), 2);
}

// Jumping straight to the final frame does not unlock frames: h* stays 0, but the
// final-frame indicator (which looks at ẑ_{H-1} regardless of M) fires.
TEST(EpisodeRewardTest, SkippingAheadIsNotProgress) {
  EpisodeReward r(FixturePlan(), FixtureViews(), FixtureParams());
  const RewardComponents c = r.Step({V(0, 1), V(0, 1)});
  EXPECT_EQ(c.h_star, 0);
  EXPECT_NEAR(c.dist, 0.0, kTol);
  EXPECT_NEAR(c.prog, 1.0, kTol);
  EXPECT_EQ(r.m(), 1);  // σ(z, ẑ_0) = 0 < θ
}

// TeViR+: the sparse reward replaces the indicator when given; without it, the indicator.
TEST(EpisodeRewardTest, SparseRewardReplacesIndicator) {
  RewardParams p = FixtureParams();
  p.use_sparse = true;
  EpisodeReward r(FixturePlan(), FixtureViews(), p);
  r.Step({V(1, 0), V(1, 0)}, 0.0);
  r.Step({V(0, 1), V(1, 0)}, 0.0);  // reaches frame 1 exactly: M = 3
  RewardComponents c = r.Step({V(0, 1), V(0, 1)}, 0.0);
  EXPECT_TRUE(c.used_sparse);
  EXPECT_NEAR(c.prog, 0.5 * 2 + 0.0, kTol);  // indicator would have given +1
  c = r.Step({V(0, 1), V(0, 1)}, 1.0);
  EXPECT_NEAR(c.prog, 0.5 * 2 + 1.0, kTol);
  c = r.Step({V(0, 1), V(0, 1)});
  EXPECT_FALSE(c.used_sparse);
  EXPECT_NEAR(c.prog, 0.5 * 2 + 1.0, kTol);
}

// The sparse reward is ignored unless TeViR+ is on.
TEST(EpisodeRewardTest, SparseIgnoredWithoutTevirPlus) {
  EpisodeReward r(FixturePlan(), FixtureViews(), FixtureParams());
  const RewardComponents c = r.Step({V(0, 1), V(0, 1)}, 0.0);
  EXPECT_FALSE(c.used_sparse);
  EXPECT_NEAR(c.prog, 1.0, kTol);
}

// The exploration term is β times the novelty, and counts in the total.
TEST(EpisodeRewardTest, ExplorationIsScaledByBeta) {
  struct Constant : ExplorationTerm {
    double Novelty(const MultiViewLatent&) override { return 2.0; }
  } novelty;
  RewardParams p = FixtureParams();
  p.beta = 0.25;
  EpisodeReward r(FixturePlan(), FixtureViews(), p, &novelty);
  const RewardComponents c = r.Step({V(1, 0), V(1, 0)});
  EXPECT_NEAR(c.expl, 0.5, kTol);
  EXPECT_NEAR(c.total, 1.5, kTol);
}

// H = 1: the only frame is both the start and the goal; M stays 1.
TEST(EpisodeRewardTest, SingleFramePlan) {
  EpisodeReward r({{V(1, 0), V(1, 0)}}, FixtureViews(), FixtureParams());
  const RewardComponents c = r.Step({V(1, 0), V(1, 0)});
  EXPECT_EQ(c.h_star, 0);
  EXPECT_NEAR(c.prog, 1.0, kTol);
  EXPECT_EQ(r.m(), 1);
}

// Bad latents are rejected and leave the pointer untouched.
TEST(EpisodeRewardTest, RejectsBadLatentsWithoutStateChange) {
  EpisodeReward r(FixturePlan(), FixtureViews(), FixtureParams());
  EXPECT_THROW(r.Step({V(1, 0)}), InvalidArgument);
  EXPECT_THROW(r.Step({V(1, 0), Eigen::VectorXf::Ones(3)}), InvalidArgument);
  EXPECT_THROW(r.Step({V(NAN, 0), V(1, 0)}), InvalidArgument);
  EXPECT_THROW(r.Step({V(1, 0), V(1, 0)}, NAN), InvalidArgument);
  EXPECT_EQ(r.m(), 1);
}

// Inconsistent plans, views and parameters fail at construction.
TEST(EpisodeRewardTest, RejectsBadConstruction) {
  EXPECT_THROW(EpisodeReward({}, FixtureViews(), FixtureParams()), InvalidArgument);
  EXPECT_THROW(EpisodeReward({{V(1, 0)}}, FixtureViews(), FixtureParams()), InvalidArgument);
  EXPECT_THROW(EpisodeReward(FixturePlan(), ViewSet{{"a", "b"}, {0.0, 0.0}}, FixtureParams()),
               InvalidArgument);
  EXPECT_THROW(EpisodeReward(FixturePlan(), ViewSet{{"a", "a"}, {1.0, 1.0}}, FixtureParams()),
               InvalidArgument);
  RewardParams p = FixtureParams();
  p.alpha = -1;
  EXPECT_THROW(EpisodeReward(FixturePlan(), FixtureViews(), p), InvalidArgument);
  p = FixtureParams();
  p.theta = NAN;
  EXPECT_THROW(EpisodeReward(FixturePlan(), FixtureViews(), p), InvalidArgument);
}

// Seeded property test over random plans and trajectories: rewards are finite and bounded,
// M never decreases, grows by at most one per step and never exceeds H, h* < M, and the same
// inputs give the same outputs.
TEST(EpisodeRewardTest, PropertiesHoldOnRandomEpisodes) {
  for (uint64_t seed = 0; seed < 200; ++seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<float> gauss(0.0f, 1.0f);
    std::uniform_int_distribution<int> horizon_dist(1, 10);
    std::uniform_int_distribution<int> dim_dist(1, 6);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    const int horizon = horizon_dist(rng);
    const int views = 1 + static_cast<int>(seed % 3);
    ViewSet set;
    std::vector<int> dims;
    for (int v = 0; v < views; ++v) {
      set.names.push_back("v" + std::to_string(v));
      set.weights.push_back(0.1 + unit(rng));
      dims.push_back(dim_dist(rng));
    }
    auto random_latent = [&] {
      MultiViewLatent z;
      for (int d : dims) {
        Eigen::VectorXf x(d);
        for (int i = 0; i < d; ++i) x[i] = gauss(rng);
        z.push_back(x);
      }
      return z;
    };
    std::vector<MultiViewLatent> plan;
    for (int h = 0; h < horizon; ++h) plan.push_back(random_latent());
    RewardParams params;
    params.theta = -0.2 + unit(rng);  // low thresholds so M moves
    params.use_sparse = (seed % 2) == 0;
    std::vector<MultiViewLatent> traj;
    for (int t = 0; t < 30; ++t) {
      // Mix random steps with noisy copies of plan frames.
      MultiViewLatent z = random_latent();
      if (t % 2 == 0) {
        z = plan[std::min(t / 2, horizon - 1)];
        for (auto& x : z) x += 0.1f * Eigen::VectorXf::Ones(x.size());
      }
      traj.push_back(z);
    }

    EpisodeReward a(plan, set, params);
    EpisodeReward b(plan, set, params);
    int prev_m = 1;
    for (size_t t = 0; t < traj.size(); ++t) {
      const double sparse = (t % 5 == 0) ? 1.0 : 0.0;
      const RewardComponents ca = a.Step(traj[t], sparse);
      const RewardComponents cb = b.Step(traj[t], sparse);
      ASSERT_TRUE(std::isfinite(ca.total)) << "seed " << seed;
      ASSERT_GE(ca.dist, -1.0 - 1e-9);
      ASSERT_LE(ca.dist, 1.0 + 1e-9);
      ASSERT_GE(ca.prog, 0.0);
      ASSERT_LE(ca.prog, params.alpha * (horizon - 1) + 1.0 + 1e-12);
      ASSERT_GE(ca.m, prev_m) << "seed " << seed;
      ASSERT_LE(ca.m, horizon);
      ASSERT_LT(ca.h_star, ca.m);
      ASSERT_LE(a.m() - ca.m, 1);
      prev_m = a.m();
      ASSERT_EQ(ca.total, cb.total);
      ASSERT_EQ(ca.h_star, cb.h_star);
      ASSERT_EQ(ca.m, cb.m);
    }
  }
}

// Per-frame thresholds (model v2): frame h + 1 unlocks on θ_h, and the success term uses
// θ_{H−1}, whatever the scalar θ says.
TEST(EpisodeRewardTest, PerFrameThresholdsGateEachUnlockAndTheSuccess) {
  RewardParams p = FixtureParams(0.1);  // the scalar would unlock and pay at once
  p.theta_frames = {0.7, 0.95, 0.9};
  EpisodeReward r(FixturePlan(), FixtureViews(), p);
  EXPECT_EQ(r.Step({V(1, 0), V(1, 0)}).m, 1);
  EXPECT_EQ(r.m(), 2);  // σ(z, ẑ_0) = 1 >= θ_0
  // σ(z, ẑ_1) = (1/√2 + 3) / 4 ≈ 0.927: enough for θ = 0.7, not for θ_1 = 0.95.
  r.Step({V(1, 1), V(1, 0)});
  EXPECT_EQ(r.m(), 2);
  r.Step({V(0, 1), V(1, 0)});  // ẑ_1 itself
  EXPECT_EQ(r.m(), 3);
  // σ(z, ẑ_2) = (1 + 3/√2) / 4 ≈ 0.780: above the scalar θ, below θ_2 = 0.9.
  RewardComponents c = r.Step({V(0, 1), V(1, 1)});
  EXPECT_NEAR(c.final_similarity, (1.0 + 3.0 * kInvSqrt2) / 4.0, kTol);
  EXPECT_NEAR(c.prog, 0.5 * c.h_star, kTol);
  c = r.Step({V(0, 1), V(0, 1)});
  EXPECT_NEAR(c.prog, 0.5 * 2 + 1.0, kTol);

  // One threshold per plan frame, each finite.
  p.theta_frames = {0.7, 0.9};
  EXPECT_THROW(EpisodeReward(FixturePlan(), FixtureViews(), p), InvalidArgument);
  p.theta_frames = {0.7, std::nan(""), 0.9};
  EXPECT_THROW(EpisodeReward(FixturePlan(), FixtureViews(), p), InvalidArgument);
}

// Centred (RewardParams::centred): every σ compares z − c with ẑ_h − c, c the plan's
// per-view mean. The plan's frames share a large component (a "background") that makes
// every raw cosine near 1; centred, the frames point apart.
TEST(EpisodeRewardTest, CentredComparesLatentsMinusThePlansMean) {
  const std::vector<MultiViewLatent> plan = {{V(10, 1)}, {V(10, 0)}, {V(10, -1)}};
  const ViewSet views{{"a"}, {1.0}};
  RewardParams p;
  p.theta = 0.9;
  p.alpha = 0.5;

  EpisodeReward raw(plan, views, p);
  raw.Step({V(10, 1)});
  // Raw: σ(z, ẑ_1) = 10 / √101 ≈ 0.995 unlocks frame 2 although z is ẑ_0's opposite side.
  RewardComponents c = raw.Step({V(10, -1)});
  EXPECT_NEAR(c.final_similarity, 1.0, kTol);
  EXPECT_EQ(raw.m(), 3);

  p.centred = true;
  EpisodeReward centred(plan, views, p);
  // c = (10, 0): centred frames (0, 1), (0, 0), (0, −1). The first step matches ẑ_0 exactly.
  c = centred.Step({V(10, 1)});
  EXPECT_NEAR(c.dist, 1.0, kTol);
  EXPECT_NEAR(c.final_similarity, -1.0, kTol);
  EXPECT_EQ(centred.m(), 2);
  // ẑ_1 − c is the zero vector: cosine 0 with anything, so frame 2 stays locked.
  c = centred.Step({V(10, -1)});
  EXPECT_EQ(c.m, 2);
  EXPECT_EQ(c.h_star, 1);  // σ = 0 against ẑ_0's −1
  EXPECT_NEAR(c.dist, 0.0, kTol);
  EXPECT_NEAR(c.final_similarity, 1.0, kTol);
  EXPECT_NEAR(c.prog, 0.5 * 1 + 1.0, kTol);  // the success term sees the centred final frame
  EXPECT_EQ(centred.m(), 2);
  // The plan is kept as given (what a restart saves), not centred.
  EXPECT_NEAR(centred.plan()[1][0][0], 10.0f, kTol);
}

TEST(EpisodeRewardTest, UnlockAheadLetsALaterFrameOpenThePlan) {
  // Four frames on a quarter circle; θ 0.99, so only a near-exact match unlocks.
  const std::vector<MultiViewLatent> plan = {
      {V(1, 0)}, {V(0.8f, 0.6f)}, {V(0.6f, 0.8f)}, {V(0, 1)}};
  const ViewSet views{{"a"}, {1.0}};
  RewardParams p;
  p.theta = 0.99;
  p.alpha = 0.5;

  // The paper's rule: reaching ẑ_2 while only ẑ_0, ẑ_1 are unlocked unlocks nothing.
  EpisodeReward ordered(plan, views, p);
  ordered.Step({V(1, 0)});
  EXPECT_EQ(ordered.m(), 2);
  RewardComponents c = ordered.Step({V(0.6f, 0.8f)});
  EXPECT_EQ(c.h_star, 1);
  EXPECT_EQ(ordered.m(), 2);

  p.unlock_ahead = true;
  EpisodeReward ahead(plan, views, p);
  ahead.Step({V(1, 0)});
  c = ahead.Step({V(0.6f, 0.8f)});
  // This step is still scored against the unlocked frames; then frames up to 3 unlock.
  EXPECT_EQ(c.h_star, 1);
  EXPECT_EQ(ahead.m(), 4);
  c = ahead.Step({V(0.6f, 0.8f)});
  EXPECT_EQ(c.h_star, 2);
  EXPECT_NEAR(c.dist, 1.0, kTol);

  // Reaching the final frame unlocks the whole plan, and never beyond H.
  EpisodeReward last(plan, views, p);
  last.Step({V(0, 1)});
  EXPECT_EQ(last.m(), 4);
  // A step that reaches no frame leaves M where it is.
  EpisodeReward none(plan, views, p);
  none.Step({V(-1, 0)});
  EXPECT_EQ(none.m(), 1);
}

TEST(EpisodeRewardTest, ProgressBetweenPaysTheWayToTheNextFrame) {
  // ẑ_0 = (1, 0), ẑ_1 = (0.8, 0.6), ẑ_2 = (0.6, 0.8): σ(ẑ_0, ẑ_1) = 0.8, σ(ẑ_1, ẑ_2) = 0.96.
  const std::vector<MultiViewLatent> plan = {{V(1, 0)}, {V(0.8f, 0.6f)}, {V(0.6f, 0.8f)}};
  const ViewSet views{{"a"}, {1.0}};
  RewardParams p;
  p.theta = 0.999;
  p.alpha = 0.5;
  p.progress_between = true;
  EpisodeReward r(plan, views, p);
  // At ẑ_0 itself: h* 0, σ(z, ẑ_1) = b, so f = 0.
  RewardComponents c = r.Step({V(1, 0)});
  EXPECT_NEAR(c.prog, 0.0, kTol);
  // Part of the way: σ(z, ẑ_0) ≈ 0.979 > σ(z, ẑ_1) ≈ 0.906, so h* 0 and
  // f = (σ(z, ẑ_1) − 0.8) / 0.2, r_prog = α f.
  c = r.Step({V(0.95f, 0.2f)});
  EXPECT_EQ(c.h_star, 0);
  const double f = ((0.8 * 0.95 + 0.6 * 0.2) / std::hypot(0.95, 0.2) - 0.8) / 0.2;
  EXPECT_NEAR(c.prog, 0.5 * f, 1e-5);
  // At ẑ_1 (h* 1, the farthest unlocked), f measures the way on to ẑ_2 and is 0 there.
  c = r.Step({V(0.8f, 0.6f)});
  EXPECT_EQ(c.h_star, 1);
  EXPECT_NEAR(c.prog, 0.5 * 1, kTol);
  // Reaching ẑ_1 unlocked ẑ_2: from a point between them, h* is 1 and f the way to ẑ_2.
  c = r.Step({V(0.75f, 0.66f)});
  EXPECT_EQ(c.h_star, 1);  // σ(z, ẑ_1) ≈ 0.997 > σ(z, ẑ_2) ≈ 0.979
  const double s2 = (0.6 * 0.75 + 0.8 * 0.66) / std::hypot(0.75, 0.66);
  EXPECT_NEAR(c.prog, 0.5 * 1 + 0.5 * (s2 - 0.96) / 0.04, 1e-4);
  // Moving away from the next frame is clipped to f = 0, never below: here h* is 0 and
  // σ(z, ẑ_1) = 0.5 / √1.25 < b = 0.8.
  c = r.Step({V(1, -0.5f)});
  EXPECT_EQ(c.h_star, 0);
  EXPECT_NEAR(c.prog, 0.0, kTol);
  // The last frame has no next one.
  EpisodeReward at_end(plan, views, p);
  at_end.RestorePointer(3);
  c = at_end.Step({V(0.6f, 0.8f)});
  EXPECT_EQ(c.h_star, 2);
  EXPECT_NEAR(c.prog, 0.5 * 2 + 1.0, kTol);  // α h* and the success term, no f
  // Off: the paper's staircase.
  p.progress_between = false;
  EpisodeReward paper(plan, views, p);
  paper.Step({V(1, 0)});
  EXPECT_NEAR(paper.Step({V(0.95f, 0.2f)}).prog, 0.0, kTol);
}

// between_from: reached measures f from where the episode stood when h* first took its value
// to θ_{h*+1}, the threshold at which ẑ_{h*+1} counts as reached.
TEST(EpisodeRewardTest, ProgressBetweenFromReachedRunsFromTheAnchorToTheThreshold) {
  const std::vector<MultiViewLatent> plan = {{V(1, 0)}, {V(0.8f, 0.6f)}, {V(0.6f, 0.8f)}};
  const ViewSet views{{"a"}, {1.0}};
  const auto sim = [](double x0, double y0, double x1, double y1) {
    return (x0 * x1 + y0 * y1) / (std::hypot(x0, y0) * std::hypot(x1, y1));
  };
  RewardParams p;
  p.theta_frames = {0.999, 0.95, 0.999};
  p.alpha = 0.5;
  p.progress_between = true;
  p.between_from = RewardParams::BetweenFrom::kReached;
  EpisodeReward r(plan, views, p);
  // The first step with h* 0 sets the anchor to its own σ(z, ẑ_1): f = 0 there.
  const double anchor = sim(0.95, 0.2, 0.8, 0.6);
  RewardComponents c = r.Step({V(0.95f, 0.2f)});
  EXPECT_EQ(c.h_star, 0);
  EXPECT_NEAR(c.prog, 0.0, kTol);
  // Closer to ẑ_1, still h* 0: f = (σ(z, ẑ_1) − anchor) / (θ_1 − anchor), below 1.
  c = r.Step({V(0.92f, 0.3f)});
  EXPECT_EQ(c.h_star, 0);
  const double f = (sim(0.92, 0.3, 0.8, 0.6) - anchor) / (0.95 - anchor);
  ASSERT_GT(f, 0.5);
  ASSERT_LT(f, 1.0);
  EXPECT_NEAR(c.prog, 0.5 * f, 1e-5);
  // The anchor stays where it was taken: back at the first pose, f is 0 again.
  EXPECT_NEAR(r.Step({V(0.95f, 0.2f)}).prog, 0.0, kTol);
  // Reaching ẑ_0 (σ 1 ≥ θ_0) unlocks ẑ_1; there σ(z, ẑ_1) = 0.8 is below the anchor: f = 0.
  EXPECT_NEAR(r.Step({V(1, 0)}).prog, 0.0, kTol);
  // At ẑ_1: h* 1 takes its own anchor σ(ẑ_1, ẑ_2) = 0.96, and reaching ẑ_1 (≥ θ_1) unlocks ẑ_2.
  c = r.Step({V(0.8f, 0.6f)});
  EXPECT_EQ(c.h_star, 1);
  EXPECT_NEAR(c.prog, 0.5 * 1, kTol);
  // Between ẑ_1 and ẑ_2: f = (σ(z, ẑ_2) − 0.96) / (θ_2 − 0.96).
  c = r.Step({V(0.75f, 0.66f)});
  EXPECT_EQ(c.h_star, 1);
  EXPECT_NEAR(c.prog, 0.5 * 1 + 0.5 * (sim(0.75, 0.66, 0.6, 0.8) - 0.96) / (0.999 - 0.96), 1e-4);

  // An anchor already past the threshold: the whole way is paid (and none below it).
  p.theta_frames = {0.999, 0.85, 0.999};
  EpisodeReward past(plan, views, p);
  EXPECT_NEAR(past.Step({V(0.95f, 0.2f)}).prog, 0.5, kTol);  // anchor 0.906 ≥ θ_1 0.85
  EXPECT_NEAR(past.Step({V(1, -0.5f)}).prog, 0.0, kTol);     // σ(z, ẑ_1) 0.45 < θ_1

  // The same steps measured from the plan (b = σ(ẑ_0, ẑ_1) = 0.8, to 1) pay otherwise.
  p.between_from = RewardParams::BetweenFrom::kPlan;
  EpisodeReward from_plan(plan, views, p);
  EXPECT_NEAR(from_plan.Step({V(0.95f, 0.2f)}).prog, 0.5 * (anchor - 0.8) / 0.2, 1e-5);

  EXPECT_EQ(ParseBetweenFrom("reached", "x"), RewardParams::BetweenFrom::kReached);
  EXPECT_EQ(ParseBetweenFrom("plan", "x"), RewardParams::BetweenFrom::kPlan);
  EXPECT_THROW(ParseBetweenFrom("sideways", "x"), InvalidArgument);
}

// One view "a" whose second coordinate carries the task while the first (the scene) dominates
// raw cosines: a plan (10, 1), (10, 0), (10, −1) and θ 0.9, α 0.5, projected by P z = 2 z_2.
struct ProjectedFixture {
  std::vector<MultiViewLatent> plan = {{V(10, 1)}, {V(10, 0)}, {V(10, -1)}};
  ViewSet views{{"a"}, {1.0}};
  std::shared_ptr<LatentProjection> projection = std::make_shared<LatentProjection>();
  RewardParams params;
  ProjectedFixture() {
    projection->views = {"a"};
    projection->maps = {(Eigen::MatrixXf(1, 2) << 0, 2).finished()};
    params.theta = 0.9;
    params.alpha = 0.5;
    params.projection = projection;
  }
};

TEST(EpisodeRewardTest, ProjectionComparesMappedLatents) {
  ProjectedFixture f;
  const std::vector<MultiViewLatent>& plan = f.plan;
  const ViewSet& views = f.views;
  const std::shared_ptr<LatentProjection>& projection = f.projection;
  RewardParams& p = f.params;

  EpisodeReward projected(plan, views, p);
  // P z = 2 z_2: frames map to 2, 0, −2. z = (3, 1) maps to 2: ẑ_0 exactly, against ẑ_2 −1.
  RewardComponents c = projected.Step({V(3, 1)});
  EXPECT_NEAR(c.dist, 1.0, kTol);
  EXPECT_NEAR(c.final_similarity, -1.0, kTol);
  EXPECT_EQ(projected.m(), 2);
  // ẑ_1 maps to 0 (cosine 0), so frame 2 stays locked although raw σ(z, ẑ_1) ≈ 0.995.
  c = projected.Step({V(10, -1)});
  EXPECT_EQ(projected.m(), 2);
  EXPECT_NEAR(c.final_similarity, 1.0, kTol);
  EXPECT_NEAR(c.dist, 0.0, kTol);
  EXPECT_NEAR(c.prog, 0.5 * 1 + 1.0, kTol);

  // Centred and projected: P(z − c) with c = (10, 0); the same as above for this map.
  p.centred = true;
  EpisodeReward both(plan, views, p);
  c = both.Step({V(-4, 1)});
  EXPECT_NEAR(c.dist, 1.0, kTol);

  // A projection for other views or latent sizes is refused when the episode starts.
  projection->maps = {Eigen::MatrixXf::Ones(1, 3)};
  EXPECT_THROW(EpisodeReward(plan, views, p), InvalidArgument);
  projection->maps = {Eigen::MatrixXf::Ones(1, 2)};
  projection->views = {"b"};
  EXPECT_THROW(EpisodeReward(plan, views, p), InvalidArgument);
}

TEST(EpisodeRewardTest, SuccessThetaTestsTheFinalFrameOnTheLatentsThemselves) {
  // P z = 2 z_2 maps the frames to 2, 0, −2, and z = (1, −1) maps onto ẑ_2 exactly.
  ProjectedFixture f;
  const std::vector<MultiViewLatent>& plan = f.plan;
  const ViewSet& views = f.views;
  RewardParams& p = f.params;

  // Compared through P, the success term pays: σ(P z, P ẑ_2) = 1 > θ.
  EpisodeReward compared(plan, views, p);
  RewardComponents c = compared.Step({V(1, -1)});
  EXPECT_NEAR(c.final_similarity, 1.0, kTol);
  EXPECT_NEAR(c.prog, 1.0, kTol);

  // On the latents themselves σ(z, ẑ_2) = 11 / (√2 √101) ≈ 0.774 < 0.9: no success, while h*,
  // r_dist and the pointer still compare through P (r_dist −1 to ẑ_0, which maps to 2).
  p.success_theta = 0.9;
  EpisodeReward raw(plan, views, p);
  c = raw.Step({V(1, -1)});
  const double raw_sim = 11.0 / (std::sqrt(2.0) * std::sqrt(101.0));
  EXPECT_NEAR(c.final_similarity, raw_sim, kTol);
  EXPECT_NEAR(c.prog, 0.0, kTol);
  EXPECT_NEAR(c.dist, -1.0, kTol);
  EXPECT_EQ(raw.m(), 1);
  // A latent along ẑ_2 itself passes: σ((20, −2), ẑ_2) = 1.
  c = raw.Step({V(20, -2)});
  EXPECT_NEAR(c.final_similarity, 1.0, kTol);
  EXPECT_NEAR(c.prog, 1.0, kTol);
  // The threshold is success_theta's, not θ_{H−1}: 0.7 lets the first latent pass.
  p.success_theta = 0.7;
  EpisodeReward lower(plan, views, p);
  EXPECT_NEAR(lower.Step({V(1, -1)}).prog, 1.0, kTol);

  // Centring is skipped too: with c = (10, 0), σ compares z itself with ẑ_2.
  p.centred = true;
  p.success_theta = 0.9;
  EpisodeReward centred(plan, views, p);
  c = centred.Step({V(1, -1)});
  EXPECT_NEAR(c.final_similarity, raw_sim, kTol);
  EXPECT_NEAR(c.prog, 0.0, kTol);

  // Without a transform it is only the success term's own threshold.
  RewardParams plain;
  plain.theta = 0.5;
  plain.success_theta = 0.999;
  EpisodeReward untransformed(plan, views, plain);
  c = untransformed.Step({V(10, -1.5f)});  // σ ≈ 0.9988
  EXPECT_GT(c.final_similarity, 0.99);
  EXPECT_NEAR(c.prog, 0.0, kTol);

  plain.success_theta = std::nan("");
  EXPECT_THROW(EpisodeReward(plan, views, plain), InvalidArgument);
}

TEST(EpisodeRewardTest, ProgressFromThePointerCountsTheFramesReached) {
  // Fixture plan (views a, b weighted 1 and 3), θ 0.7, α 0.5.
  RewardParams p = FixtureParams();
  p.progress_from = RewardParams::ProgressFrom::kPointer;
  EpisodeReward pointer(FixturePlan(), FixtureViews(), p);
  EpisodeReward paper(FixturePlan(), FixtureViews(), FixtureParams());
  // ẑ_0 itself: h* 0, and frame 1 unlocks on this step, so the pointer pays α·(2 − 1).
  RewardComponents c = pointer.Step({V(1, 0), V(1, 0)});
  RewardComponents d = paper.Step({V(1, 0), V(1, 0)});
  EXPECT_EQ(c.h_star, 0);
  EXPECT_EQ(c.m, 1);
  EXPECT_EQ(pointer.m(), 2);
  EXPECT_NEAR(c.prog, 0.5, kTol);
  EXPECT_NEAR(d.prog, 0.0, kTol);
  EXPECT_NEAR(c.total, c.dist + 0.5, kTol);
  // ẑ_1: h* 1, frame 2 unlocks: α·2 against the paper's α·1.
  c = pointer.Step({V(0, 1), V(1, 0)});
  d = paper.Step({V(0, 1), V(1, 0)});
  EXPECT_EQ(c.h_star, 1);
  EXPECT_NEAR(c.prog, 1.0 + 0.0, kTol);  // σ(z, ẑ_2) = 0.25 < θ: no success
  EXPECT_NEAR(d.prog, 0.5, kTol);
  // Back at ẑ_0: the paper's α·h* falls to 0; the pointer's frames reached stay at α·2.
  c = pointer.Step({V(1, 0), V(1, 0)});
  d = paper.Step({V(1, 0), V(1, 0)});
  EXPECT_EQ(c.h_star, 0);
  EXPECT_NEAR(c.prog, 1.0, kTol);
  EXPECT_NEAR(d.prog, 0.0, kTol);
  EXPECT_NEAR(c.dist, d.dist, kTol);

  // progress_between measures from ẑ_{h*}: refused with the pointer.
  p.progress_between = true;
  EXPECT_THROW(EpisodeReward(FixturePlan(), FixtureViews(), p), InvalidArgument);
  EXPECT_EQ(ParseProgressFrom("pointer", "x"), RewardParams::ProgressFrom::kPointer);
  EXPECT_EQ(ParseProgressFrom("argmax", "x"), RewardParams::ProgressFrom::kArgmax);
  EXPECT_THROW(ParseProgressFrom("pointers", "x"), InvalidArgument);
}

TEST(EpisodeRewardTest, DistToTheFarthestFrameComparesWithTheFrameTheUnlockTestLooksAt) {
  // Fixture plan (views a, b weighted 1 and 3), θ 0.7, α 0.5.
  RewardParams p = FixtureParams();
  p.dist_to = RewardParams::DistTo::kFarthest;
  EpisodeReward farthest(FixturePlan(), FixtureViews(), p);
  EpisodeReward paper(FixturePlan(), FixtureViews(), FixtureParams());
  // M = 1: ẑ_0 is both h* and the farthest frame.
  RewardComponents c = farthest.Step({V(1, 0), V(1, 0)});
  RewardComponents d = paper.Step({V(1, 0), V(1, 0)});
  EXPECT_NEAR(c.dist, 1.0, kTol);
  EXPECT_NEAR(d.dist, 1.0, kTol);
  // M = 2, z = ẑ_0: the paper pays σ(z, ẑ_0) = 1; the farthest frame ẑ_1 gives (0 + 3)/4,
  // which reaches θ, so frame 2 unlocks under both rules. h* and r_prog are the paper's.
  c = farthest.Step({V(1, 0), V(1, 0)});
  d = paper.Step({V(1, 0), V(1, 0)});
  EXPECT_NEAR(c.dist, 0.75, kTol);
  EXPECT_NEAR(d.dist, 1.0, kTol);
  EXPECT_EQ(c.h_star, 0);
  EXPECT_NEAR(c.prog, d.prog, kTol);
  EXPECT_EQ(farthest.m(), 3);
  EXPECT_EQ(paper.m(), 3);
  // M = 3, z = ẑ_1: the paper pays σ(z, ẑ_1) = 1; ẑ_2 gives (1 + 0)/4.
  c = farthest.Step({V(0, 1), V(1, 0)});
  d = paper.Step({V(0, 1), V(1, 0)});
  EXPECT_NEAR(c.dist, 0.25, kTol);
  EXPECT_NEAR(d.dist, 1.0, kTol);
  EXPECT_EQ(c.h_star, 1);
  EXPECT_NEAR(c.prog, 0.5, kTol);
  EXPECT_NEAR(c.total, 0.25 + 0.5, kTol);

  EXPECT_EQ(ParseDistTo("farthest", "x"), RewardParams::DistTo::kFarthest);
  EXPECT_EQ(ParseDistTo("argmax", "x"), RewardParams::DistTo::kArgmax);
  try {
    ParseDistTo("last", "tasks.a.dist_to");
    ADD_FAILURE() << "\"last\" was accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("tasks.a.dist_to must be \"argmax\" or \"farthest\""),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace tevir
