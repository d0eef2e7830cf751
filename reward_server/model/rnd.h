#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "reward_server/core/exploration.h"

namespace tevir {

/// Sizes of the Random Network Distillation exploration term.
struct RndConfig {
  int input_dim = 0;  ///< floats of a whole observation's latent (all views)
  int hidden = 256;
  int output_dim = 64;
  double learning_rate = 1e-4;
  uint64_t seed = 0;  ///< the fixed random target network (and the predictor's initialisation)
  void Validate() const;
};

/// RND (DESIGN.md §2): a fixed random target network f and a predictor f̂ trained online to
/// match it, both over the observation's latent (the views' latents one after another).
/// Novelty(z) is the prediction error ‖f̂(z) − f(z)‖² / output_dim divided by the running
/// standard deviation of the errors seen so far (1 for the first observation); after scoring,
/// one Adam step trains the predictor on z, so familiar latents become less novel. Thread-safe:
/// calls are serialised by a mutex (one instance serves every episode of a task).
class RndExploration final : public ExplorationTerm {
 public:
  explicit RndExploration(const RndConfig& config);
  ~RndExploration() override;

  /// Throws InvalidArgument if the latent's total size is not input_dim.
  double Novelty(const MultiViewLatent& z) override;
  /// The raw prediction error of z, without training or updating statistics.
  double Error(const MultiViewLatent& z) const;

  /// Everything (both networks, the optimizer, the running statistics) to `path`, through a
  /// temporary file and a rename. Load throws InvalidArgument saying what is wrong.
  void Save(const std::string& path) const;
  static std::unique_ptr<RndExploration> Load(const std::string& path);

  const RndConfig& config() const { return config_; }
  /// Predictor updates so far.
  int64_t updates() const;

 private:
  struct Impl;
  RndConfig config_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tevir
