#include "clients/eval/robustness.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <random>

#include "base/check.h"
#include "reward_server/core/episode_reward.h"

namespace tevir::eval {
namespace {

std::vector<const RgbImage*> Pointers(const std::vector<RgbImage>& views) {
  std::vector<const RgbImage*> out;
  for (const RgbImage& v : views) out.push_back(&v);
  return out;
}

// round(fraction · H) distinct generated frame indices in [1, H), chosen by `rng`.
std::vector<size_t> PickFrames(size_t horizon, double fraction, std::mt19937_64& rng) {
  std::vector<size_t> candidates(horizon - 1);
  std::iota(candidates.begin(), candidates.end(), 1);
  std::shuffle(candidates.begin(), candidates.end(), rng);
  const size_t k = std::min(
      candidates.size(), static_cast<size_t>(std::lround(fraction * static_cast<double>(horizon))));
  candidates.resize(k);
  return candidates;
}

}  // namespace

std::string Perturbation::name() const {
  char buf[64];
  switch (kind) {
    case Kind::kNone:
      return "clean";
    case Kind::kNoise:
      std::snprintf(buf, sizeof(buf), "noise %g dB", snr_db);
      return buf;
    case Kind::kIrrelevant:
      std::snprintf(buf, sizeof(buf), "irrelevant %g%%", 100.0 * fraction);
      return buf;
    case Kind::kShuffled:
      std::snprintf(buf, sizeof(buf), "shuffled %g%%", 100.0 * fraction);
      return buf;
  }
  return "?";
}

std::vector<Perturbation> PaperPerturbations() {
  using K = Perturbation::Kind;
  std::vector<Perturbation> out = {{K::kNone, 0, 0}};
  for (double snr : {30.0, 25.0, 20.0, 15.0, 10.0}) out.push_back({K::kNoise, snr, 0});
  for (double f : {0.125, 0.25}) out.push_back({K::kIrrelevant, 0, f});
  for (double f : {0.125, 0.25}) out.push_back({K::kShuffled, 0, f});
  return out;
}

PlanImages Perturb(const PlanImages& plan, const Perturbation& p,
                   const std::vector<RgbImage>& irrelevant, uint64_t seed) {
  TEVIR_THROW_UNLESS(plan.size() >= 2, "a plan to perturb needs at least 2 frames");
  PlanImages out = plan;
  std::mt19937_64 rng(seed);
  switch (p.kind) {
    case Perturbation::Kind::kNone:
      break;
    case Perturbation::Kind::kNoise: {
      double power = 0.0;
      size_t n = 0;
      for (size_t h = 1; h < plan.size(); ++h) {
        for (const RgbImage& v : plan[h]) {
          for (uint8_t x : v.pixels) power += (x / 255.0) * (x / 255.0);
          n += v.pixels.size();
        }
      }
      const double sigma =
          std::sqrt(power / std::max<size_t>(n, 1) / std::pow(10.0, p.snr_db / 10.0));
      std::normal_distribution<double> noise(0.0, sigma);
      for (size_t h = 1; h < out.size(); ++h) {
        for (RgbImage& v : out[h]) {
          for (uint8_t& x : v.pixels) {
            const double y = std::clamp(x / 255.0 + noise(rng), 0.0, 1.0);
            x = static_cast<uint8_t>(std::lround(y * 255.0));
          }
        }
      }
      break;
    }
    case Perturbation::Kind::kIrrelevant:
      TEVIR_THROW_UNLESS(irrelevant.size() == plan[0].size(), "irrelevant frame has ",
                         irrelevant.size(), " views, the plan ", plan[0].size());
      for (size_t h : PickFrames(plan.size(), p.fraction, rng)) out[h] = irrelevant;
      break;
    case Perturbation::Kind::kShuffled:
      for (size_t h : PickFrames(plan.size(), p.fraction, rng)) {
        std::uniform_int_distribution<size_t> other(0, plan.size() - 2);
        size_t src = other(rng);
        if (src >= h) ++src;  // any frame but h itself
        out[h] = plan[src];
      }
      break;
  }
  return out;
}

std::vector<MultiViewLatent> EncodeFrames(const ImageEncoder& encoder,
                                          const std::vector<std::vector<RgbImage>>& frames) {
  std::vector<MultiViewLatent> out;
  out.reserve(frames.size());
  for (const std::vector<RgbImage>& f : frames) out.push_back(encoder.EncodeViews(Pointers(f)));
  return out;
}

std::vector<double> Rescore(const ImageEncoder& encoder, const ViewSet& views,
                            const RewardParams& params, const PlanImages& plan,
                            const std::vector<MultiViewLatent>& observations,
                            const std::vector<double>& sparse) {
  TEVIR_THROW_UNLESS(sparse.size() == observations.size(), observations.size(),
                     " observations but ", sparse.size(), " sparse rewards");
  std::vector<MultiViewLatent> latents;
  for (const std::vector<RgbImage>& f : plan) latents.push_back(encoder.EncodeViews(Pointers(f)));
  EpisodeReward reward(std::move(latents), views, params);
  std::vector<double> out;
  out.reserve(observations.size());
  for (size_t t = 0; t < observations.size(); ++t) {
    out.push_back(reward.Step(observations[t], sparse[t]).total);
  }
  return out;
}

}  // namespace tevir::eval
