#include "clients/eval/robustness.h"

#include <cmath>

#include <gtest/gtest.h>

#include "clients/synthetic_scene.h"
#include "reward_server/core/episode_reward.h"

namespace tevir::eval {
namespace {

// An 8-frame plan of the synthetic scene's expert.
PlanImages Plan() {
  const SyntheticScene scene(2);
  PlanImages plan;
  for (int h = 0; h < 8; ++h) plan.push_back(scene.Render(scene.ExpertState(h / 7.0)));
  return plan;
}

bool Same(const std::vector<RgbImage>& a, const std::vector<RgbImage>& b) {
  for (size_t v = 0; v < a.size(); ++v) {
    if (a[v].pixels != b[v].pixels) return false;
  }
  return true;
}

TEST(PerturbTest, TheSettingsOfThePaper) {
  std::vector<std::string> names;
  for (const Perturbation& p : PaperPerturbations()) names.push_back(p.name());
  EXPECT_EQ(names, (std::vector<std::string>{"clean", "noise 30 dB", "noise 25 dB", "noise 20 dB",
                                             "noise 15 dB", "noise 10 dB", "irrelevant 12.5%",
                                             "irrelevant 25%", "shuffled 12.5%", "shuffled 25%"}));
}

TEST(PerturbTest, NoiseHasTheAskedSnrAndSparesTheFirstFrame) {
  const PlanImages plan = Plan();
  for (double snr : {30.0, 20.0, 10.0}) {
    const PlanImages noisy = Perturb(plan, {Perturbation::Kind::kNoise, snr, 0}, {}, 1);
    EXPECT_TRUE(Same(noisy[0], plan[0]));
    double signal = 0, noise = 0;
    for (size_t h = 1; h < plan.size(); ++h) {
      for (size_t v = 0; v < plan[h].size(); ++v) {
        for (size_t i = 0; i < plan[h][v].pixels.size(); ++i) {
          const double x = plan[h][v].pixels[i] / 255.0;
          const double y = noisy[h][v].pixels[i] / 255.0;
          signal += x * x;
          noise += (y - x) * (y - x);
        }
      }
    }
    // Clipping at 0 and 1 takes a little noise away, so the SNR measured is at least the one
    // asked and close to it.
    const double measured = 10.0 * std::log10(signal / noise);
    EXPECT_GT(measured, snr - 0.3) << snr;
    EXPECT_LT(measured, snr + 1.5) << snr;
  }
}

TEST(PerturbTest, ReplacesTheAskedShareOfFrames) {
  const PlanImages plan = Plan();
  const SyntheticScene other(9);
  const std::vector<RgbImage> irrelevant = other.Render(other.RandomState(3));
  for (double fraction : {0.125, 0.25}) {
    const size_t k = static_cast<size_t>(std::lround(fraction * 8));
    const PlanImages a =
        Perturb(plan, {Perturbation::Kind::kIrrelevant, 0, fraction}, irrelevant, 5);
    size_t replaced = 0;
    for (size_t h = 0; h < 8; ++h) {
      if (!Same(a[h], plan[h])) {
        EXPECT_GT(h, 0u);
        EXPECT_TRUE(Same(a[h], irrelevant));
        ++replaced;
      }
    }
    EXPECT_EQ(replaced, k);

    const PlanImages s = Perturb(plan, {Perturbation::Kind::kShuffled, 0, fraction}, {}, 5);
    size_t moved = 0;
    for (size_t h = 0; h < 8; ++h) {
      if (Same(s[h], plan[h])) continue;
      ++moved;
      bool from_plan = false;
      for (size_t j = 0; j < 8; ++j) from_plan = from_plan || (j != h && Same(s[h], plan[j]));
      EXPECT_TRUE(from_plan) << "frame " << h << " is not another frame of the plan";
    }
    EXPECT_EQ(moved, k);
  }
  // Reproducible from the seed; clean is the plan itself.
  const PlanImages x = Perturb(plan, {Perturbation::Kind::kNoise, 15, 0}, {}, 7);
  const PlanImages y = Perturb(plan, {Perturbation::Kind::kNoise, 15, 0}, {}, 7);
  for (size_t h = 0; h < 8; ++h) EXPECT_TRUE(Same(x[h], y[h]));
  const PlanImages c = Perturb(plan, {}, {}, 7);
  for (size_t h = 0; h < 8; ++h) EXPECT_TRUE(Same(c[h], plan[h]));
  EXPECT_THROW(Perturb({plan[0]}, {}, {}, 1), std::exception);
  EXPECT_THROW(Perturb(plan, {Perturbation::Kind::kIrrelevant, 0, 0.25}, {plan[0][0]}, 1),
               std::exception);
}

TEST(RescoreTest, MatchesTheRewardCore) {
  const PixelEncoder encoder(64, 64, 16);
  const PlanImages plan = Plan();
  const SyntheticScene scene(2);
  std::vector<std::vector<RgbImage>> frames;
  for (int t = 0; t < 30; ++t) frames.push_back(scene.Render(scene.ExpertState(t / 29.0)));
  const ViewSet views{{"left", "top", "close"}, {1, 1, 1}};
  RewardParams params;
  params.theta = 0.99;
  const std::vector<MultiViewLatent> latents = EncodeFrames(encoder, frames);
  const std::vector<double> sparse(frames.size(), 0.0);
  const std::vector<double> r = Rescore(encoder, views, params, plan, latents, sparse);
  ASSERT_EQ(r.size(), frames.size());

  std::vector<MultiViewLatent> plan_latents;
  for (const auto& f : plan) plan_latents.push_back(encoder.EncodeViews({&f[0], &f[1], &f[2]}));
  EpisodeReward direct(plan_latents, views, params);
  for (size_t t = 0; t < frames.size(); ++t) {
    EXPECT_DOUBLE_EQ(r[t], direct.Step(latents[t], 0.0).total) << t;
  }
  EXPECT_THROW(Rescore(encoder, views, params, plan, latents, {}), std::exception);
}

}  // namespace
}  // namespace tevir::eval
