#include "reward_server/core/episode_reward.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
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
  TEVIR_THROW_UNLESS(!success_theta || std::isfinite(*success_theta),
                     "success_theta must be finite, got ", success_theta.value_or(0.0));
  // The bounds keep every OK reward finite: dist is at most 1 per view weight, prog at most H,
  // and the exploration term is finite; 1e3 is far above any useful value. θ only compares
  // (θ > 1 never unlocks), so finite is enough.
  TEVIR_THROW_UNLESS(std::isfinite(alpha) && alpha >= 0.0 && alpha <= kMaxCoefficient,
                     "alpha must be in [0, ", kMaxCoefficient, "], got ", alpha);
  TEVIR_THROW_UNLESS(std::isfinite(beta) && beta >= 0.0 && beta <= kMaxCoefficient,
                     "beta must be in [0, ", kMaxCoefficient, "], got ", beta);
  // progress_between pays the way from ẑ_{h*}; under the pointer there is no h* to start from.
  TEVIR_THROW_UNLESS(!(progress_between && progress_from == ProgressFrom::kPointer),
                     "progress_between needs progress_from: argmax");
}

namespace {

// `text` as one of two named values of an enum; throws InvalidArgument naming `where`.
template <typename Enum>
Enum ParseChoice(const std::string& text, const std::string& where, const char* first_name,
                 Enum first, const char* second_name, Enum second) {
  if (text == first_name) return first;
  TEVIR_THROW_UNLESS(text == second_name, where, " must be \"", first_name, "\" or \"", second_name,
                     "\", got \"", text, "\"");
  return second;
}

}  // namespace

RewardParams::BetweenFrom ParseBetweenFrom(const std::string& text, const std::string& where) {
  return ParseChoice(text, where, "plan", RewardParams::BetweenFrom::kPlan, "reached",
                     RewardParams::BetweenFrom::kReached);
}

RewardParams::ProgressFrom ParseProgressFrom(const std::string& text, const std::string& where) {
  return ParseChoice(text, where, "argmax", RewardParams::ProgressFrom::kArgmax, "pointer",
                     RewardParams::ProgressFrom::kPointer);
}

RewardParams::DistTo ParseDistTo(const std::string& text, const std::string& where) {
  return ParseChoice(text, where, "argmax", RewardParams::DistTo::kArgmax, "farthest",
                     RewardParams::DistTo::kFarthest);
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
  if (params_.projection) {
    std::vector<int> dims;
    for (const Eigen::VectorXf& v : plan_[0]) dims.push_back(static_cast<int>(v.size()));
    params_.projection->CheckFits(views_.names, dims);
  }
  if (params_.centred) centre_ = MeanOfFrames(plan_);
  if (transformed()) {
    compare_.reserve(plan_.size());
    for (const MultiViewLatent& frame : plan_) compare_.push_back(Compared(frame));
  }
  between_anchor_.assign(plan_.size(), std::numeric_limits<double>::quiet_NaN());
  if (params_.progress_between) {
    const std::vector<MultiViewLatent>& frames = transformed() ? compare_ : plan_;
    for (size_t h = 0; h + 1 < frames.size(); ++h) {
      neighbour_similarity_.push_back(ViewSimilarity(frames[h], frames[h + 1], views_.weights));
    }
  }
}

MultiViewLatent EpisodeReward::Compared(const MultiViewLatent& z) const {
  MultiViewLatent out = params_.centred ? Subtract(z, centre_) : z;
  if (params_.projection) out = params_.projection->Apply(out);
  return out;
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
  if (transformed()) shifted = Compared(z);
  const MultiViewLatent& zc = transformed() ? shifted : z;
  const std::vector<MultiViewLatent>& frames = transformed() ? compare_ : plan_;
  // Each frame's similarity is computed at most once per step, whichever rule asks first.
  step_similarity_.assign(static_cast<size_t>(horizon_h), std::numeric_limits<double>::quiet_NaN());
  const auto similarity = [&](int h) {
    double& s = step_similarity_[static_cast<size_t>(h)];
    if (std::isnan(s)) s = ViewSimilarity(zc, frames[h], views_.weights);
    return s;
  };

  // h* = argmax over the unlocked frames [0, M-1]; the strict '>' keeps the lowest on ties.
  double best = -2.0;
  double sim_last_unlocked = 0.0;
  for (int h = 0; h < m_; ++h) {
    const double s = similarity(h);
    if (s > best) {
      best = s;
      out.h_star = h;
    }
    if (h == m_ - 1) sim_last_unlocked = s;
  }
  // r_dist: the paper's σ(z_t, ẑ_{h*}), or under DistTo::kFarthest σ(z_t, ẑ_{M_t−1}).
  out.dist = params_.dist_to == RewardParams::DistTo::kFarthest ? sim_last_unlocked : best;
  // The success term's σ: as compared, or on the latents themselves under success_theta.
  const bool success_raw = params_.success_theta.has_value();
  out.final_similarity = success_raw && transformed()
                             ? ViewSimilarity(z, plan_[horizon_h - 1], views_.weights)
                             : similarity(horizon_h - 1);
  const double success_threshold =
      success_raw ? *params_.success_theta : params_.ThetaAt(horizon_h - 1);

  // Progress: α h* plus the success term (indicator on the final frame, or the sparse reward).
  out.used_sparse = params_.use_sparse && sparse.has_value();
  const double success =
      out.used_sparse ? *sparse : (out.final_similarity > success_threshold ? 1.0 : 0.0);
  // Under ProgressFrom::kPointer, α·(M_{t+1} − 1) is added once the pointer has moved, below.
  const bool from_pointer = params_.progress_from == RewardParams::ProgressFrom::kPointer;
  out.prog = (from_pointer ? 0.0 : params_.alpha * out.h_star) + success;
  if (params_.progress_between && out.h_star + 1 < horizon_h) {
    // How far from ẑ_{h*} toward ẑ_{h*+1}: f runs from 0 at the start b to 1 at the end top.
    const double s = similarity(out.h_star + 1);
    double f = 0.0;
    if (params_.between_from == RewardParams::BetweenFrom::kReached) {
      double& anchor = between_anchor_[static_cast<size_t>(out.h_star)];
      if (std::isnan(anchor)) anchor = s;
      const double top = params_.ThetaAt(out.h_star + 1);
      // An end at or below the start: all of the way once the end is reached, none before.
      f = top - anchor > 1e-9 ? std::clamp((s - anchor) / (top - anchor), 0.0, 1.0)
                              : (s >= top ? 1.0 : 0.0);
    } else {
      const double b = neighbour_similarity_[static_cast<size_t>(out.h_star)];
      f = b < 1.0 ? std::clamp((s - b) / (1.0 - b), 0.0, 1.0) : 0.0;
    }
    out.prog += params_.alpha * f;
  }

  // Exploration: β · novelty, skipped entirely when β is 0.
  if (params_.beta > 0.0 && exploration_ != nullptr) {
    out.expl = params_.beta * exploration_->Novelty(z);
  }

  // Unlock the next plan frame once the farthest unlocked one is reached.
  const int m_before = m_;
  if (sim_last_unlocked >= params_.ThetaAt(m_ - 1) && m_ < horizon_h) ++m_;
  if (params_.unlock_ahead) {
    // A locked frame h reached unlocks the frames up to h + 1 (h + 1 = H: all of them).
    for (int h = horizon_h - 1; h >= m_before && h + 2 > m_; --h) {
      if (similarity(h) >= params_.ThetaAt(h)) {
        m_ = std::min(h + 2, horizon_h);
        break;
      }
    }
  }
  if (from_pointer) out.prog += params_.alpha * (m_ - 1);
  out.total = out.dist + out.prog + out.expl;
  return out;
}

}  // namespace tevir
