#include "reward_server/core/episode_metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>

#include "base/check.h"
#include "reward_server/core/key_frames.h"
#include "reward_server/core/similarity.h"

namespace tevir {

UnlockTiming MeasureUnlockTiming(const std::vector<uint32_t>& m, int horizon, int success_step) {
  TEVIR_THROW_UNLESS(!m.empty(), "unlock timing needs the rewards of at least one step");
  TEVIR_THROW_UNLESS(horizon >= 2, "unlock timing needs a plan of H >= 2 frames, not ", horizon);
  TEVIR_THROW_UNLESS(success_step >= 1, "unlock timing needs a first success at step T >= 1, not ",
                     success_step);
  UnlockTiming out;
  out.success_step = success_step;
  out.expert_steps = KeyFrameIndices(success_step, horizon);
  const int last = static_cast<int>(m.size()) - 1;
  out.unlock_steps.assign(static_cast<size_t>(horizon), last);
  // The first step reporting M_t >= h + 1, per frame.
  for (int h = 0; h < horizon; ++h) {
    for (int t = 0; t <= last; ++t) {
      if (m[static_cast<size_t>(t)] >= static_cast<uint32_t>(h + 1)) {
        out.unlock_steps[static_cast<size_t>(h)] = t;
        break;
      }
    }
  }
  double sum = 0.0;
  for (int h = 1; h < horizon; ++h) {
    const auto i = static_cast<size_t>(h);
    sum += std::abs(out.unlock_steps[i] - out.expert_steps[i]) / static_cast<double>(success_step);
    if (h >= 2 && out.expert_steps[i] > 0) {
      out.ratios.push_back(out.unlock_steps[i] / static_cast<double>(out.expert_steps[i]));
    }
  }
  out.error = sum / (horizon - 1);
  return out;
}

double Median(std::vector<double> values) {
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  const size_t mid = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(mid), values.end());
  const double upper = values[mid];
  if (values.size() % 2 == 1) return upper;
  const double lower =
      *std::max_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(mid));
  return 0.5 * (lower + upper);
}

LinearProbe LinearProbe::Fit(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y, double ridge) {
  TEVIR_THROW_UNLESS(x.rows() >= 1 && x.cols() >= 1 && y.cols() >= 1,
                     "a probe needs at least one sample, feature and target (", x.rows(), " × ",
                     x.cols(), " features, ", y.cols(), " targets)");
  TEVIR_THROW_UNLESS(x.rows() == y.rows(), "a probe needs one target row per feature row (",
                     x.rows(), " against ", y.rows(), ")");
  TEVIR_THROW_UNLESS(ridge >= 0.0 && std::isfinite(ridge), "the probe's ridge must be >= 0, not ",
                     ridge);
  TEVIR_THROW_UNLESS(x.allFinite() && y.allFinite(), "the probe's samples must be finite");
  const Eigen::RowVectorXd x_mean = x.colwise().mean();
  const Eigen::RowVectorXd y_mean = y.colwise().mean();
  const Eigen::MatrixXd xc = x.rowwise() - x_mean;
  const Eigen::MatrixXd yc = y.rowwise() - y_mean;
  Eigen::MatrixXd gram = xc.transpose() * xc;
  // A tiny floor keeps the system solvable when ridge is 0 and the features are degenerate.
  const double scale = std::max(gram.trace() / static_cast<double>(x.cols()), 1e-12);
  gram.diagonal().array() += ridge * scale + 1e-9 * scale;
  LinearProbe probe;
  probe.weights_ = gram.ldlt().solve(xc.transpose() * yc);
  probe.bias_ = y_mean - x_mean * probe.weights_;
  return probe;
}

Eigen::MatrixXd LinearProbe::Predict(const Eigen::MatrixXd& x) const {
  TEVIR_THROW_UNLESS(x.cols() == weights_.rows(), "the probe takes ", weights_.rows(),
                     " features, not ", x.cols());
  return (x * weights_).rowwise() + bias_;
}

double RSquared(const Eigen::MatrixXd& y, const Eigen::MatrixXd& predicted) {
  TEVIR_THROW_UNLESS(y.rows() == predicted.rows() && y.cols() == predicted.cols(),
                     "R² needs predictions of the targets' shape (", y.rows(), " × ", y.cols(),
                     " against ", predicted.rows(), " × ", predicted.cols(), ")");
  if (y.rows() < 2) return std::numeric_limits<double>::quiet_NaN();
  const Eigen::RowVectorXd mean = y.colwise().mean();
  const double total = (y.rowwise() - mean).squaredNorm();
  if (!(total > 0.0)) return std::numeric_limits<double>::quiet_NaN();
  return 1.0 - (y - predicted).squaredNorm() / total;
}

ViewRange MeasureViewRange(const std::vector<MultiViewLatent>& frames, int success_step) {
  TEVIR_THROW_UNLESS(success_step >= 1 && static_cast<size_t>(success_step) < frames.size(),
                     "the range needs a success step T in [1, ", frames.size(), "), not ",
                     success_step);
  const size_t views = frames[0].size();
  ViewRange out;
  out.first_to_success.assign(views, 0.0);
  out.neighbours.assign(views, 0.0);
  const auto t_end = static_cast<size_t>(success_step);
  for (size_t v = 0; v < views; ++v) {
    for (size_t t = 0; t <= t_end; ++t) {
      TEVIR_THROW_UNLESS(frames[t].size() == views, "frame ", t, " has ", frames[t].size(),
                         " views, the first ", views);
    }
    out.first_to_success[v] = Cosine(frames[0][v], frames[t_end][v]);
    double sum = 0.0;
    for (size_t t = 0; t < t_end; ++t) sum += Cosine(frames[t][v], frames[t + 1][v]);
    out.neighbours[v] = sum / static_cast<double>(t_end);
  }
  return out;
}

template <size_t N>
void LatentProbeSet<N>::Add(const MultiViewLatent& z, const Target& y, Kind kind, uint64_t group) {
  Eigen::Index size = 0;
  for (const Eigen::VectorXf& v : z) size += v.size();
  TEVIR_THROW_UNLESS(rows_.empty() || rows_.front().x.size() == size, "a probe sample of ", size,
                     " values; the first had ", rows_.empty() ? 0 : rows_.front().x.size());
  Row row{Eigen::VectorXd(size), y, kind, group};
  Eigen::Index at = 0;
  for (const Eigen::VectorXf& v : z) {
    row.x.segment(at, v.size()) = v.cast<double>();
    at += v.size();
  }
  rows_.push_back(std::move(row));
}

template <size_t N>
void LatentProbeSet<N>::AddReal(const MultiViewLatent& z, const Target& y, bool held_out,
                                uint64_t group) {
  Add(z, y, held_out ? Kind::kHeldOut : Kind::kFit, group);
}

template <size_t N>
void LatentProbeSet<N>::AddPlan(const MultiViewLatent& z, const Target& y) {
  Add(z, y, Kind::kPlan, 0);
}

template <size_t N>
typename LatentProbeSet<N>::Result LatentProbeSet<N>::Evaluate() const {
  // The rows of one kind (and, for fitting rows, of the validation groups or the others).
  auto gather = [&](auto keep) {
    std::vector<const Row*> picked;
    for (const Row& r : rows_) {
      if (keep(r)) picked.push_back(&r);
    }
    const Eigen::Index d = rows_.empty() ? 0 : rows_.front().x.size();
    std::pair<Eigen::MatrixXd, Eigen::MatrixXd> xy{
        Eigen::MatrixXd(static_cast<Eigen::Index>(picked.size()), d),
        Eigen::MatrixXd(static_cast<Eigen::Index>(picked.size()), static_cast<Eigen::Index>(N))};
    for (size_t i = 0; i < picked.size(); ++i) {
      const auto row = static_cast<Eigen::Index>(i);
      xy.first.row(row) = picked[i]->x.transpose();
      for (size_t k = 0; k < N; ++k) {
        xy.second(row, static_cast<Eigen::Index>(k)) = picked[i]->y[k];
      }
    }
    return xy;
  };
  const auto fit = gather([](const Row& r) { return r.kind == Kind::kFit; });
  const auto train = gather([](const Row& r) { return r.kind == Kind::kFit && r.group % 4 != 3; });
  const auto valid = gather([](const Row& r) { return r.kind == Kind::kFit && r.group % 4 == 3; });
  TEVIR_THROW_UNLESS(train.first.rows() >= 2 && valid.first.rows() >= 2,
                     "the probe needs fitting rows in at least two groups (", train.first.rows(),
                     " to fit, ", valid.first.rows(), " to choose the ridge)");
  Result out;
  double best = -std::numeric_limits<double>::infinity();
  for (double ridge : {1e-4, 1e-3, 1e-2, 1e-1, 1.0, 10.0, 100.0}) {
    const LinearProbe p = LinearProbe::Fit(train.first, train.second, ridge);
    const double r2 = RSquared(valid.second, p.Predict(valid.first));
    if (r2 > best) {
      best = r2;
      out.ridge = ridge;
    }
  }
  const LinearProbe probe = LinearProbe::Fit(fit.first, fit.second, out.ridge);
  const auto held = gather([](const Row& r) { return r.kind == Kind::kHeldOut; });
  const auto plan = gather([](const Row& r) { return r.kind == Kind::kPlan; });
  const double nan = std::numeric_limits<double>::quiet_NaN();
  out.r2_real = held.first.rows() > 0 ? RSquared(held.second, probe.Predict(held.first)) : nan;
  out.r2_plan = plan.first.rows() > 0 ? RSquared(plan.second, probe.Predict(plan.first)) : nan;
  out.fit_rows = static_cast<size_t>(fit.first.rows());
  out.heldout_rows = static_cast<size_t>(held.first.rows());
  out.plan_rows = static_cast<size_t>(plan.first.rows());
  return out;
}

template class LatentProbeSet<1>;
template class LatentProbeSet<3>;

std::vector<std::array<double, 1>> ObjectProgress(const std::vector<double>& joint,
                                                  int success_step) {
  TEVIR_THROW_UNLESS(success_step >= 1 && static_cast<size_t>(success_step) < joint.size(),
                     "success step ", success_step, " outside the ", joint.size(),
                     " steps of the joint's trajectory");
  const double travel = joint[static_cast<size_t>(success_step)] - joint.front();
  std::vector<std::array<double, 1>> out;
  if (std::abs(travel) < 1e-6) return out;
  for (double j : joint) out.push_back({(j - joint.front()) / travel});
  return out;
}

ViewRange AddExpertEpisode(const std::vector<MultiViewLatent>& latents,
                           const std::vector<std::array<double, 3>>& hand, int success_step,
                           const std::vector<MultiViewLatent>& plan, bool held_out, uint64_t group,
                           HandProbeSet* probe) {
  ViewRange range = MeasureViewRange(latents, success_step);
  TEVIR_THROW_UNLESS(hand.size() > static_cast<size_t>(success_step), "hand positions for ",
                     hand.size(), " steps, the episode succeeded at step ", success_step);
  for (int t = 0; t <= success_step; t += 2) {
    probe->AddReal(latents[static_cast<size_t>(t)], hand[static_cast<size_t>(t)], held_out, group);
  }
  if (plan.empty()) return range;
  const std::vector<int> key = KeyFrameIndices(success_step, static_cast<int>(plan.size()));
  for (size_t h = 1; h < plan.size(); ++h) {
    probe->AddPlan(plan[h], hand[static_cast<size_t>(key[h])]);
  }
  return range;
}

void AddObjectSamples(const std::vector<MultiViewLatent>& latents,
                      const std::vector<std::array<double, 1>>& progress, int success_step,
                      const std::vector<MultiViewLatent>& plan, bool held_out, uint64_t group,
                      ObjectProbeSet* probe) {
  if (progress.empty()) return;
  const auto need = static_cast<size_t>(success_step) + 1;
  TEVIR_THROW_UNLESS(success_step >= 1 && latents.size() >= need && progress.size() >= need,
                     "object samples up to step ", success_step, " need that many latents (",
                     latents.size(), ") and progress values (", progress.size(), ")");
  for (size_t t = 0; t < need; t += 2) probe->AddReal(latents[t], progress[t], held_out, group);
  if (plan.empty()) return;
  const std::vector<int> key = KeyFrameIndices(success_step, static_cast<int>(plan.size()));
  for (size_t h = 1; h < plan.size(); ++h) {
    probe->AddPlan(plan[h], progress[static_cast<size_t>(key[h])]);
  }
}

}  // namespace tevir
