#include "reward_server/core/phase_projection.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <utility>

#include <Eigen/Dense>

#include "base/check.h"

namespace tevir {

void PhaseFitOptions::Validate() const {
  TEVIR_THROW_UNLESS(bins >= 2 && bins <= 1000, "bins must be in [2, 1000], got ", bins);
  TEVIR_THROW_UNLESS(dims >= 1, "dims must be >= 1, got ", dims);
  TEVIR_THROW_UNLESS(std::isfinite(ridge) && ridge > 0.0, "ridge must be > 0, got ", ridge);
}

LatentProjection FitPhaseProjection(const std::vector<PhaseEpisode>& episodes,
                                    const std::vector<std::string>& views,
                                    const PhaseFitOptions& options) {
  options.Validate();
  TEVIR_THROW_UNLESS(!episodes.empty(), "the phase fit needs at least one episode");
  TEVIR_THROW_UNLESS(!views.empty(), "the phase fit needs at least one view");
  const int n_views = static_cast<int>(views.size());
  TEVIR_THROW_UNLESS(
      !episodes[0].latents.empty() && static_cast<int>(episodes[0].latents[0].size()) == n_views,
      "episode 0's latents do not have the ", n_views, " views");
  const Eigen::Index d = episodes[0].latents[0][0].size();
  TEVIR_THROW_UNLESS(d > 0, "latents are empty");
  TEVIR_THROW_UNLESS(options.dims <= d, "dims ", options.dims, " exceed the latent size ", d);
  for (size_t e = 0; e < episodes.size(); ++e) {
    TEVIR_THROW_UNLESS(static_cast<int>(episodes[e].latents.size()) >= options.bins, "episode ", e,
                       " has ", episodes[e].latents.size(), " frames, fewer than the ",
                       options.bins, " phases");
    for (const MultiViewLatent& z : episodes[e].latents) {
      TEVIR_THROW_UNLESS(static_cast<int>(z.size()) == n_views, "episode ", e, " has a frame of ",
                         z.size(), " views, expected ", n_views);
      for (const Eigen::VectorXf& x : z) {
        TEVIR_THROW_UNLESS(x.size() == d && x.allFinite(), "episode ", e, " has a latent of size ",
                           x.size(), " (expected ", d, ") or a non-finite one");
      }
    }
  }

  LatentProjection out;
  out.views = views;
  for (int v = 0; v < n_views; ++v) {
    // Class sums and counts, keyed by (task, bin).
    std::map<std::pair<int, int>, std::pair<Eigen::VectorXd, double>> classes;
    for (const PhaseEpisode& ep : episodes) {
      const int frames = static_cast<int>(ep.latents.size());
      for (int t = 0; t < frames; ++t) {
        const int bin = static_cast<int>(static_cast<int64_t>(options.bins) * t / frames);
        auto [it, fresh] = classes.try_emplace({ep.task, bin}, Eigen::VectorXd::Zero(d), 0.0);
        it->second.first += ep.latents[t][v].cast<double>();
        it->second.second += 1.0;
      }
    }
    std::map<std::pair<int, int>, Eigen::VectorXd> class_mean;
    std::map<int, std::pair<Eigen::VectorXd, double>> task_sum;
    for (const auto& [key, sum] : classes) {
      class_mean[key] = sum.first / sum.second;
      auto [it, fresh] = task_sum.try_emplace(key.first, Eigen::VectorXd::Zero(d), 0.0);
      it->second.first += sum.first;
      it->second.second += sum.second;
    }
    Eigen::MatrixXd within = Eigen::MatrixXd::Zero(d, d);
    double total = 0.0;
    for (const PhaseEpisode& ep : episodes) {
      const int frames = static_cast<int>(ep.latents.size());
      Eigen::MatrixXd dev(d, frames);
      for (int t = 0; t < frames; ++t) {
        const int bin = static_cast<int>(static_cast<int64_t>(options.bins) * t / frames);
        dev.col(t) = ep.latents[t][v].cast<double>() - class_mean.at({ep.task, bin});
      }
      within.noalias() += dev * dev.transpose();
      total += frames;
    }
    Eigen::MatrixXd between = Eigen::MatrixXd::Zero(d, d);
    for (const auto& [key, sum] : classes) {
      const auto& task = task_sum.at(key.first);
      const Eigen::VectorXd diff = class_mean.at(key) - task.first / task.second;
      between.noalias() += sum.second * diff * diff.transpose();
    }
    within /= total;
    between /= total;
    within.diagonal().array() += options.ridge * within.trace() / static_cast<double>(d) + 1e-12;
    Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> solver(between, within);
    TEVIR_THROW_UNLESS(solver.info() == Eigen::Success,
                       "the phase fit's eigenproblem failed in view '", views[v], "'");
    // Eigenvalues ascend; the eigenvectors come normalised to wᵀ S_w w = 1.
    Eigen::MatrixXf map(options.dims, d);
    for (int r = 0; r < options.dims; ++r) {
      const Eigen::Index col = d - 1 - r;
      const double lambda = std::max(0.0, solver.eigenvalues()[col]);
      Eigen::VectorXd w = solver.eigenvectors().col(col) * std::sqrt(lambda);
      // A sign convention, so that a refit of the same data gives the same file.
      Eigen::Index arg = 0;
      w.cwiseAbs().maxCoeff(&arg);
      if (w[arg] < 0) w = -w;
      map.row(r) = w.transpose().cast<float>();
    }
    out.maps.push_back(std::move(map));
  }
  char note[160];
  std::snprintf(note, sizeof(note), "phase discriminant: %zu episodes, %d bins, %d dims, ridge %g",
                episodes.size(), options.bins, options.dims, options.ridge);
  out.note = note;
  out.Validate();
  return out;
}

}  // namespace tevir
