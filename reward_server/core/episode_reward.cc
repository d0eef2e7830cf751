#include "reward_server/core/episode_reward.h"

#include <cmath>
#include <utility>

#include "base/check.h"
#include "reward_server/core/similarity.h"

namespace tevir {

void RewardParams::Validate() const {
  TEVIR_THROW_UNLESS(std::isfinite(theta), "theta must be finite, got ", theta);
  for (size_t h = 0; h < theta_frames.size(); ++h) {
    TEVIR_THROW_UNLESS(std::isfinite(theta_frames[h]), "theta_frames[", h, "] must be finite, got ",
                       theta_frames[h]);
  }
  // The bounds keep every OK reward finite: dist is at most 1 per view weight, prog at most H,
  // and the exploration term is finite; 1e3 is far above any useful value. θ only compares
  // (θ > 1 never unlocks), so finite is enough.
  TEVIR_THROW_UNLESS(std::isfinite(alpha) && alpha >= 0.0 && alpha <= kMaxCoefficient,
                     "alpha must be in [0, ", kMaxCoefficient, "], got ", alpha);
  TEVIR_THROW_UNLESS(std::isfinite(beta) && beta >= 0.0 && beta <= kMaxCoefficient,
                     "beta must be in [0, ", kMaxCoefficient, "], got ", beta);
}

EpisodeReward::EpisodeReward(std::vector<MultiViewLatent> plan, ViewSet views, RewardParams params,
                             ExplorationTerm* exploration)
    : plan_(std::move(plan)), views_(std::move(views)), params_(params), exploration_(exploration) {
  views_.Validate();
  params_.Validate();
  TEVIR_THROW_UNLESS(!plan_.empty(), "a plan needs H >= 1 frames");
  TEVIR_THROW_UNLESS(params_.theta_frames.empty() || params_.theta_frames.size() == plan_.size(),
                     "theta_frames has ", params_.theta_frames.size(),
                     " values, the plan has H = ", plan_.size(), " frames");
  for (size_t h = 0; h < plan_.size(); ++h) {
    TEVIR_THROW_UNLESS(static_cast<int>(plan_[h].size()) == views_.size(), "plan frame ", h,
                       " has ", plan_[h].size(), " views, expected ", views_.size());
    for (int v = 0; v < views_.size(); ++v) {
      TEVIR_THROW_UNLESS(plan_[h][v].size() == plan_[0][v].size() && plan_[h][v].size() > 0,
                         "plan frame ", h, " view '", views_.names[v], "' has size ",
                         plan_[h][v].size(), ", expected ", plan_[0][v].size(), " (> 0)");
      TEVIR_THROW_UNLESS(plan_[h][v].allFinite(), "plan frame ", h, " view '", views_.names[v],
                         "' is not finite");
    }
  }
  if (params_.centred) {
    centre_ = MeanOfFrames(plan_);
    compare_.reserve(plan_.size());
    for (const MultiViewLatent& frame : plan_) compare_.push_back(Subtract(frame, centre_));
  }
}

void EpisodeReward::CheckLatent(const MultiViewLatent& z) const {
  TEVIR_THROW_UNLESS(static_cast<int>(z.size()) == views_.size(), "observation has ", z.size(),
                     " views, the plan has ", views_.size());
  for (int v = 0; v < views_.size(); ++v) {
    TEVIR_THROW_UNLESS(z[v].size() == plan_[0][v].size(), "view '", views_.names[v],
                       "' latent has size ", z[v].size(), ", the plan's has ", plan_[0][v].size());
    TEVIR_THROW_UNLESS(z[v].allFinite(), "view '", views_.names[v],
                       "' latent is not finite (NaN or Inf)");
  }
}

RewardComponents EpisodeReward::Step(const MultiViewLatent& z, std::optional<double> sparse) {
  CheckLatent(z);
  TEVIR_THROW_UNLESS(!sparse || std::isfinite(*sparse), "sparse reward is not finite");
  const int horizon_h = horizon();
  RewardComponents out;
  out.m = m_;
  MultiViewLatent shifted;
  if (params_.centred) shifted = Subtract(z, centre_);
  const MultiViewLatent& zc = params_.centred ? shifted : z;
  const std::vector<MultiViewLatent>& frames = params_.centred ? compare_ : plan_;

  // h* = argmax over the unlocked frames [0, M-1]; the strict '>' keeps the lowest on ties.
  double best = -2.0;
  double sim_last_unlocked = 0.0;
  for (int h = 0; h < m_; ++h) {
    const double s = ViewSimilarity(zc, frames[h], views_.weights);
    if (s > best) {
      best = s;
      out.h_star = h;
    }
    if (h == m_ - 1) sim_last_unlocked = s;
  }
  out.dist = best;
  out.final_similarity = (m_ == horizon_h)
                             ? sim_last_unlocked
                             : ViewSimilarity(zc, frames[horizon_h - 1], views_.weights);

  // Progress: α h* plus the success term (indicator on the final frame, or the sparse reward).
  out.used_sparse = params_.use_sparse && sparse.has_value();
  const double success = out.used_sparse
                             ? *sparse
                             : (out.final_similarity > params_.ThetaAt(horizon_h - 1) ? 1.0 : 0.0);
  out.prog = params_.alpha * out.h_star + success;

  // Exploration: β · novelty, skipped entirely when β is 0.
  if (params_.beta > 0.0 && exploration_ != nullptr) {
    out.expl = params_.beta * exploration_->Novelty(z);
  }
  out.total = out.dist + out.prog + out.expl;

  // Unlock the next plan frame once the farthest unlocked one is reached.
  if (sim_last_unlocked >= params_.ThetaAt(m_ - 1) && m_ < horizon_h) ++m_;
  return out;
}

}  // namespace tevir
