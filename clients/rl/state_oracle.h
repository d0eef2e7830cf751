#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "clients/rl/environment.h"

namespace tevir::sim {
class SimEnv;
}

namespace tevir::rl {

/// A diagnostic reward, not the paper's (docs/rl.md, "TeViR's equations on the simulator's
/// state"): the TeViR equations of docs/reward.md with the image latents replaced by the sim's
/// low-dimensional state and the generated plan by the scripted expert's own states at the key
/// frames' times. It asks whether the equations (pointer, h*, r_dist, r_prog, the final-frame
/// test) teach this agent when the similarity measures what the task changes.
struct StateOracleOptions {
  int horizon = 8;        ///< H key frames
  double alpha = 0.125;   ///< α of r_prog = α·h* + 1[σ(s, ŝ_{H−1}) > θ]
  double length_m = 0.1;  ///< σ(s, ŝ) = exp(−d(s, ŝ) / length_m)
  double reach_m = 0.05;  ///< θ = exp(−reach_m / length_m): a frame is reached within reach_m
  bool object = true;     ///< d adds the object's distance to the hand's
  /// r_dist = σ(s, ŝ_{M−1}), the frame whose unlock comes next, in place of σ(s, ŝ_{h*})
  /// (the server's `dist_to: farthest`, docs/reward.md).
  bool dist_to_farthest = false;
  /// false: r_t = r_prog alone (the paper's no-dist ablation on the oracle).
  bool dist = true;
  /// The final-frame test 1[·] of r_prog on the object alone: the object within reach_m of
  /// the final key state's object, wherever the hand is (docs/rl.md). false: σ(s, ŝ_{H−1}) > θ.
  bool final_object = false;
  /// W in r_prog = α·h* + W·1[final] (the paper's W is 1). With α ≥ θ and W ≥ α·H an unlock
  /// never lowers r_t under dist_to_farthest and one step at the goal outweighs any step short
  /// of it (docs/rl.md, "A monotone form").
  double final_weight = 1.0;
  /// With final_object, the test's tolerance as a fraction of the object's travel in the plan,
  /// final_fraction·|ŝ_{H−1,obj} − ŝ_{0,obj}|, in place of reach_m (0: reach_m). A fixed 5 cm
  /// passes a button pressed 3 of its 8 cm (docs/rl.md, "The pointer's detours").
  double final_fraction = 0.0;
  /// The pointer may pass up to `skip` frames: reaching any frame j of M−1 … M−1+skip sets
  /// M = min(j + 2, H) (0, the paper's rule: only ŝ_{M−1} unlocks the next frame).
  int skip = 0;
  /// r_prog's first term α·(M_{t+1} − 1), the frames reached so far (M after this step's
  /// update), in place of α·h* (the server's `progress_from: pointer`, docs/reward.md): with
  /// dist_to_farthest and α ≥ θ every unlock then raises r_t (docs/rl.md, "The pointer's
  /// detours").
  bool progress_from_pointer = false;
  double theta() const;
};

/// d(a, b) in metres: the hand's distance (state 0..2) plus, with `object`, the object's
/// (state 4..6; SimEnv::State's layout). Throws InvalidArgument for a state of < 7 values.
double OracleDistance(const std::vector<double>& a, const std::vector<double>& b, bool object);

/// The plan: the scripted expert's states on `seed`, run in `env` from its reset to its first
/// success T (to the episode's end if it never succeeds), at steps round(h·T/(H−1)) for
/// h = 0..H−1. Frame 0 is the reset state.
std::vector<std::vector<double>> ExpertKeyStates(sim::SimEnv* env, uint64_t seed, int horizon);

/// One episode's pointer and reward, per docs/reward.md's equations with σ on states:
/// h* = argmax over the unlocked frames, r_dist = σ(s, ŝ_{h*}) (σ(s, ŝ_{M−1}) with
/// dist_to_farthest), r_prog = α·h* (α·(M_{t+1} − 1) with progress_from_pointer)
/// + W·1[σ(s, ŝ_{H−1}) > θ] (with final_object,
/// 1[|obj − ŝ_{H−1,obj}| < reach_m or the final_fraction tolerance]), and M grows by one when
/// σ(s, ŝ_{M−1}) ≥ θ (M_0 = 1; with skip, to j + 2 for the farthest reached frame j ≤ M−1+skip).
class StateOracleReward {
 public:
  struct Step {
    double total = 0.0, dist = 0.0, prog = 0.0;
    int m = 0;  ///< M_t before this step's update
    int h_star = 0;
    bool final = false;  ///< the final-frame test passed
  };
  StateOracleReward(std::vector<std::vector<double>> plan, const StateOracleOptions& options);
  Step Score(const std::vector<double>& state);
  int m() const { return m_; }

 private:
  double Sigma(const std::vector<double>& s, int h) const;
  std::vector<std::vector<double>> plan_;
  StateOracleOptions options_;
  double theta_;
  double final_tolerance_m_;  ///< the object test's tolerance (final_object)
  int m_ = 1;
};

/// Wraps an environment: at each Reset it runs the expert on the same seed in its own SimEnv
/// for the plan (checking that both resets give the same state), and each Step's parts carry
/// the oracle's r_t and M (RewardParts::oracle, oracle_m). The inner environment's own
/// rewards (the server's) are passed through unchanged.
class StateOracleEnvironment : public Environment {
 public:
  StateOracleEnvironment(std::unique_ptr<Environment> inner, const std::string& task,
                         int max_episode_steps, const StateOracleOptions& options);
  ~StateOracleEnvironment() override;

  int state_dim() const override { return inner_->state_dim(); }
  int action_dim() const override { return inner_->action_dim(); }
  StepOutcome Reset(uint64_t seed) override;
  StepOutcome Step(const std::vector<double>& action) override;
  double sim_seconds() const override { return inner_->sim_seconds(); }
  double reward_seconds() const override { return inner_->reward_seconds(); }

 private:
  std::unique_ptr<Environment> inner_;
  std::unique_ptr<sim::SimEnv> expert_env_;
  StateOracleOptions options_;
  std::unique_ptr<StateOracleReward> episode_;
};

}  // namespace tevir::rl
