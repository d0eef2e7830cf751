#include "reward_server/core/episode_metrics.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "base/check.h"
#include "reward_server/core/key_frames.h"

namespace tevir {
namespace {

// u_h is the first step reporting M >= h + 1, e_h the expert's key frame steps, and the error
// and ratios follow the definitions (hand-computed: H = 4, T = 6, so e = 0, 2, 4, 6).
TEST(EpisodeMetricsTest, UnlockTimingHandComputed) {
  const std::vector<uint32_t> m = {1, 2, 2, 2, 3, 3, 3, 4, 4};
  const UnlockTiming u = MeasureUnlockTiming(m, 4, 6);
  EXPECT_EQ(u.unlock_steps, (std::vector<int>{0, 1, 4, 7}));
  EXPECT_EQ(u.expert_steps, (std::vector<int>{0, 2, 4, 6}));
  EXPECT_DOUBLE_EQ(u.error, (1.0 / 6 + 0.0 / 6 + 1.0 / 6) / 3);
  ASSERT_EQ(u.ratios.size(), 2u);
  EXPECT_DOUBLE_EQ(u.ratios[0], 4.0 / 4);
  EXPECT_DOUBLE_EQ(u.ratios[1], 7.0 / 6);
}

// A frame never unlocked counts as the episode's last step; a pointer that runs ahead gives
// small ratios.
TEST(EpisodeMetricsTest, NeverUnlockedCountsAsTheEnd) {
  const std::vector<uint32_t> never = {1, 2, 2, 2, 2, 2, 2, 2, 2, 2};
  const UnlockTiming late = MeasureUnlockTiming(never, 4, 6);
  EXPECT_EQ(late.unlock_steps, (std::vector<int>{0, 1, 9, 9}));
  const std::vector<uint32_t> ahead = {1, 2, 3, 4, 4, 4, 4, 4, 4, 4};
  const UnlockTiming early = MeasureUnlockTiming(ahead, 4, 6);
  EXPECT_EQ(early.unlock_steps, (std::vector<int>{0, 1, 2, 3}));
  EXPECT_LT(early.ratios[1], 0.6);
  EXPECT_DOUBLE_EQ(late.error, (1.0 + 5.0 + 3.0) / 6 / 3);
  EXPECT_DOUBLE_EQ(early.error, (1.0 + 2.0 + 3.0) / 6 / 3);
}

// Bad inputs are rejected.
TEST(EpisodeMetricsTest, UnlockTimingRejectsBadArguments) {
  EXPECT_THROW(MeasureUnlockTiming({}, 8, 10), InvalidArgument);
  EXPECT_THROW(MeasureUnlockTiming({1, 2}, 1, 10), InvalidArgument);
  EXPECT_THROW(MeasureUnlockTiming({1, 2}, 8, 0), InvalidArgument);
}

// The median of odd and even counts, and NaN for none.
TEST(EpisodeMetricsTest, Median) {
  EXPECT_DOUBLE_EQ(Median({3.0, 1.0, 2.0}), 2.0);
  EXPECT_DOUBLE_EQ(Median({4.0, 1.0, 3.0, 2.0}), 2.5);
  EXPECT_TRUE(std::isnan(Median({})));
}

// The probe recovers a linear map from noiseless samples (R² = 1), and a map it cannot see
// scores near 0 on held-out samples.
TEST(EpisodeMetricsTest, ProbeRecoversALinearMap) {
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  const int rows = 200, d = 10;
  Eigen::MatrixXd x(rows, d), w(d, 3);
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < d; ++j) x(i, j) = n(rng);
  for (int j = 0; j < d; ++j)
    for (int k = 0; k < 3; ++k) w(j, k) = n(rng);
  Eigen::MatrixXd y = x * w;
  y.rowwise() += Eigen::RowVector3d(1.0, -2.0, 0.5);
  const LinearProbe probe = LinearProbe::Fit(x.topRows(150), y.topRows(150), 0.0);
  EXPECT_EQ(probe.features(), d);
  EXPECT_EQ(probe.targets(), 3);
  EXPECT_GT(RSquared(y.bottomRows(50), probe.Predict(x.bottomRows(50))), 0.999999);

  // Targets independent of the features: the fit explains nothing held out.
  Eigen::MatrixXd noise(rows, 3);
  for (int i = 0; i < rows; ++i)
    for (int k = 0; k < 3; ++k) noise(i, k) = n(rng);
  const LinearProbe blind = LinearProbe::Fit(x.topRows(150), noise.topRows(150), 1.0);
  EXPECT_LT(RSquared(noise.bottomRows(50), blind.Predict(x.bottomRows(50))), 0.1);
}

// R²: 1 for a perfect prediction, 0 for each column's mean, NaN without variance; shapes are
// checked.
TEST(EpisodeMetricsTest, RSquaredDefinition) {
  Eigen::MatrixXd y(4, 2);
  y << 1, 10, 2, 20, 3, 30, 4, 40;
  EXPECT_DOUBLE_EQ(RSquared(y, y), 1.0);
  Eigen::MatrixXd mean(4, 2);
  mean.col(0).setConstant(2.5);
  mean.col(1).setConstant(25.0);
  EXPECT_NEAR(RSquared(y, mean), 0.0, 1e-12);
  EXPECT_TRUE(std::isnan(RSquared(Eigen::MatrixXd::Ones(4, 2), mean)));
  EXPECT_THROW(RSquared(y, Eigen::MatrixXd::Zero(3, 2)), InvalidArgument);
  EXPECT_THROW(LinearProbe::Fit(y, Eigen::MatrixXd::Zero(3, 1), 0.0), InvalidArgument);
  EXPECT_THROW(LinearProbe::Fit(y, Eigen::MatrixXd::Zero(4, 1), -1.0), InvalidArgument);
  const LinearProbe p = LinearProbe::Fit(y, y, 0.1);
  EXPECT_THROW(p.Predict(Eigen::MatrixXd::Zero(2, 3)), InvalidArgument);
}

// Range per view: the cosine from the first to the success frame, and the mean cosine of
// neighbouring frames (hand-computed on 2-d latents turning by 30° a step in view 0; view 1
// constant).
TEST(EpisodeMetricsTest, ViewRangeHandComputed) {
  std::vector<MultiViewLatent> frames;
  for (int t = 0; t < 5; ++t) {
    const double a = t * M_PI / 6;
    Eigen::VectorXf turning(2), still(2);
    turning << static_cast<float>(std::cos(a)), static_cast<float>(std::sin(a));
    still << 1.0f, 2.0f;
    frames.push_back({turning, still});
  }
  const ViewRange r = MeasureViewRange(frames, 3);  // T = 3: 90° from the first
  ASSERT_EQ(r.first_to_success.size(), 2u);
  EXPECT_NEAR(r.first_to_success[0], 0.0, 1e-6);
  EXPECT_NEAR(r.neighbours[0], std::cos(M_PI / 6), 1e-6);
  EXPECT_NEAR(r.first_to_success[1], 1.0, 1e-6);
  EXPECT_NEAR(r.neighbours[1], 1.0, 1e-6);
  EXPECT_THROW(MeasureViewRange(frames, 0), InvalidArgument);
  EXPECT_THROW(MeasureViewRange(frames, 5), InvalidArgument);
}

// The hand probe set: latents that encode the hand linearly give R² near 1 on held-out real
// frames; plan frames whose latents say nothing of the hand score near or below 0; too few
// groups to choose the ridge is an error.
TEST(EpisodeMetricsTest, HandProbeSetSeparatesInformativeFromBlindFrames) {
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::MatrixXf mix(8, 3);
  for (int i = 0; i < 8; ++i)
    for (int k = 0; k < 3; ++k) mix(i, k) = static_cast<float>(n(rng));
  auto latent_of = [&](const std::array<double, 3>& hand) {
    const Eigen::Vector3f h(static_cast<float>(hand[0]), static_cast<float>(hand[1]),
                            static_cast<float>(hand[2]));
    Eigen::VectorXf a = mix.topRows(4) * h, b = mix.bottomRows(4) * h;
    return MultiViewLatent{a, b};
  };
  HandProbeSet set;
  EXPECT_THROW(set.Evaluate(), InvalidArgument);
  for (uint64_t episode = 0; episode < 8; ++episode) {
    for (int t = 0; t < 20; ++t) {
      const std::array<double, 3> hand = {n(rng), n(rng), n(rng)};
      set.AddReal(latent_of(hand), hand, episode >= 6, episode);
    }
  }
  for (int i = 0; i < 40; ++i) {
    Eigen::VectorXf a(4), b(4);
    for (int k = 0; k < 4; ++k) {
      a[k] = static_cast<float>(n(rng));
      b[k] = static_cast<float>(n(rng));
    }
    set.AddPlan({a, b}, {n(rng), n(rng), n(rng)});
  }
  const HandProbeSet::Result r = set.Evaluate();
  EXPECT_EQ(r.fit_rows, 120u);
  EXPECT_EQ(r.heldout_rows, 40u);
  EXPECT_EQ(r.plan_rows, 40u);
  EXPECT_GT(r.r2_real, 0.99);
  EXPECT_LT(r.r2_plan, 0.2);
  EXPECT_THROW(set.AddPlan({Eigen::VectorXf::Zero(3)}, {0, 0, 0}), InvalidArgument);
}

// One expert episode adds its range and the probe's samples: every second real frame up to
// the success (T = 6: t = 0, 2, 4, 6) and the plan's frames 1..H−1 (H = 4), each against the
// hand at its key frame step; a plan-less episode adds real frames only.
TEST(EpisodeMetricsTest, AddExpertEpisodeSamplesRealAndPlanFrames) {
  std::vector<MultiViewLatent> latents;
  std::vector<std::array<double, 3>> hand;
  for (int t = 0; t < 8; ++t) {
    Eigen::VectorXf v(2);
    v << 1.0f, static_cast<float>(t);
    latents.push_back({v});
    hand.push_back({static_cast<double>(t), 0, 0});
  }
  const std::vector<MultiViewLatent> plan(latents.begin(), latents.begin() + 4);
  HandProbeSet probe;
  const ViewRange r = AddExpertEpisode(latents, hand, 6, plan, false, 0, &probe);
  EXPECT_EQ(r.first_to_success.size(), 1u);
  EXPECT_DOUBLE_EQ(r.first_to_success[0], MeasureViewRange(latents, 6).first_to_success[0]);
  EXPECT_EQ(probe.size(), 4u + 3u);
  HandProbeSet real_only;
  AddExpertEpisode(latents, hand, 6, {}, true, 0, &real_only);
  EXPECT_EQ(real_only.size(), 4u);
  // Too few hand positions for the success step.
  EXPECT_THROW(
      AddExpertEpisode(latents, std::vector<std::array<double, 3>>(hand.begin(), hand.begin() + 5),
                       6, plan, false, 0, &probe),
      InvalidArgument);
}

// The object probe's target is the task joint's travel as a fraction of its travel by the
// success step; a joint that did not move gives no target, and a success step outside the
// trajectory is an error.
TEST(EpisodeMetricsTest, ObjectProgressIsTheJointsFractionOfItsTravel) {
  const auto p = ObjectProgress({0.2, 0.2, 0.15, 0.1, 0.0, -0.02}, 4);
  ASSERT_EQ(p.size(), 6u);
  EXPECT_DOUBLE_EQ(p[0][0], 0.0);
  EXPECT_NEAR(p[2][0], 0.25, 1e-12);
  EXPECT_NEAR(p[4][0], 1.0, 1e-12);
  EXPECT_NEAR(p[5][0], 1.1, 1e-12);  // past the success, the fraction goes on
  EXPECT_TRUE(ObjectProgress({0.3, 0.3, 0.3}, 2).empty());
  EXPECT_THROW(ObjectProgress({0.0, 1.0}, 2), InvalidArgument);
  EXPECT_THROW(ObjectProgress({0.0, 1.0}, 0), InvalidArgument);
}

// The object probe samples an episode as the hand probe does, with the progress as target: a
// latent that carries the progress linearly gives R² near 1 on held-out frames; an episode
// whose object never moved adds nothing; progress shorter than the success step is an error.
TEST(EpisodeMetricsTest, AddObjectSamplesFitsTheProgress) {
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0.0, 1.0);
  ObjectProbeSet probe;
  for (uint64_t episode = 0; episode < 8; ++episode) {
    std::vector<MultiViewLatent> latents;
    std::vector<double> joint;
    for (int t = 0; t < 12; ++t) {
      const double j = 0.01 * t * (1.0 + 0.1 * static_cast<double>(episode));
      joint.push_back(j);
      Eigen::VectorXf v(3);
      v << 0.0f, static_cast<float>(n(rng)), 1.0f;
      latents.push_back({v});
    }
    const auto progress = ObjectProgress(joint, 10);
    // The latent holds the fraction itself (first cell), plus noise in the second.
    for (int t = 0; t < 12; ++t) latents[t][0][0] = static_cast<float>(progress[t][0]);
    // A plan that shows the expert's frames at the key frame steps scores like real frames.
    std::vector<MultiViewLatent> plan;
    for (int k : KeyFrameIndices(10, 4)) plan.push_back(latents[static_cast<size_t>(k)]);
    AddObjectSamples(latents, progress, 10, plan, episode >= 6, episode, &probe);
  }
  EXPECT_EQ(probe.size(), 8u * (6u + 3u));
  const ObjectProbeSet::Result r = probe.Evaluate();
  EXPECT_GT(r.r2_real, 0.99);
  EXPECT_GT(r.r2_plan, 0.99);
  const size_t before = probe.size();
  AddObjectSamples({}, {}, 10, {}, false, 0, &probe);
  EXPECT_EQ(probe.size(), before);
  std::vector<MultiViewLatent> latents(12, MultiViewLatent{Eigen::VectorXf::Ones(3)});
  EXPECT_THROW(AddObjectSamples(latents, std::vector<std::array<double, 1>>(5, {0.5}), 10, {},
                                false, 0, &probe),
               InvalidArgument);
}

}  // namespace
}  // namespace tevir
