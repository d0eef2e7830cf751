#pragma once

#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "clients/rl/policy.h"

namespace tevir::rl {

/// SAC's hyperparameters (docs/rl.md gives the values chosen and why).
struct SacConfig {
  int hidden = 128;        ///< units per hidden layer, actor and critics
  int layers = 2;          ///< hidden layers
  double actor_lr = 3e-4;  ///< Adam learning rates
  double critic_lr = 3e-4;
  double alpha_lr = 3e-4;
  double gamma = 0.99;      ///< discount
  double tau = 0.005;       ///< Polyak rate of the target critics
  double init_alpha = 0.1;  ///< initial entropy coefficient
  /// Target entropy of the automatic tuning; NaN (the default) means −action_dim.
  double target_entropy = std::numeric_limits<double>::quiet_NaN();
  int actor_update_every = 1;  ///< actor and α updated on every k-th critic update
  double log_std_min = -5.0;   ///< range of the actor's log σ (tanh-squashed into it)
  double log_std_max = 2.0;
  bool critic_layer_norm = false;  ///< LayerNorm after each critic hidden layer (RLPD, DroQ)
  uint64_t seed = 1;               ///< network initialisation
  std::string device = "cpu";      ///< libtorch device of the learner ("cpu", "cuda", "cuda:1")
  /// Throws InvalidArgument naming the bad value.
  void Validate() const;
};

/// One minibatch, row-major: `size` rows of state_dim / action_dim floats.
struct Batch {
  int size = 0;
  std::vector<float> state;       ///< size × state_dim
  std::vector<float> action;      ///< size × action_dim, each in [-1, 1]
  std::vector<float> reward;      ///< size
  std::vector<float> next_state;  ///< size × state_dim
  std::vector<float> discount;    ///< size: γ^0-style mask, 0 at a true terminal, else 1
};

/// What one update measured.
struct UpdateStats {
  double critic_loss = 0.0;
  double actor_loss = 0.0;
  double alpha = 0.0;
  double entropy = 0.0;  ///< −mean log π of the batch's sampled actions
  double q_mean = 0.0;
};

/// Soft Actor-Critic (Haarnoja et al. 2018, with automatic entropy tuning) in libtorch, on CPU
/// or CUDA: twin Q networks with Polyak-averaged targets, a tanh-squashed Gaussian actor and
/// a learned entropy coefficient α. Time-limit ends are not terminals (`discount` 1), as in
/// Meta-World, where episodes are truncated at max_steps.
///
/// Not thread-safe: one thread updates; other threads act through Snapshot() copies.
class SacAgent {
 public:
  SacAgent(const SacConfig& config, int state_dim, int action_dim);
  ~SacAgent();
  SacAgent(const SacAgent&) = delete;
  SacAgent& operator=(const SacAgent&) = delete;

  /// One gradient step of both critics (and, every actor_update_every, of the actor and α),
  /// then the targets' Polyak update. Throws InvalidArgument on a batch of the wrong shape.
  UpdateStats Update(const Batch& batch);
  /// The actor's current weights, for acting elsewhere.
  PolicySnapshot Snapshot() const;

  /// Networks, targets, optimisers, α and the update count to `path`, through a temporary
  /// file and a rename. Load throws InvalidArgument when the file does not match this agent's
  /// sizes or is not a SAC checkpoint.
  void Save(const std::string& path) const;
  void Load(const std::string& path);

  int64_t updates() const;
  double alpha() const;
  const SacConfig& config() const { return config_; }
  int state_dim() const { return state_dim_; }
  int action_dim() const { return action_dim_; }

 private:
  struct Impl;
  SacConfig config_;
  int state_dim_;
  int action_dim_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tevir::rl
