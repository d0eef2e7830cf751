#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

struct mjModel_;
struct mjData_;

namespace tevir::sim {

/// Options of one simulated environment.
struct SimOptions {
  /// Physics steps per env step are fixed (5 × 2.5 ms, Meta-World's frame skip); this repeats
  /// the whole env step (same action) per agent step, as DrQ-v2's action_repeat does.
  int action_repeat = 1;
  /// Agent steps per episode before `done` (the first step after reset is step 1).
  int max_steps = 150;
};

/// What one agent step returns.
struct StepResult {
  bool success = false;       ///< the task's success test holds now
  bool ever_success = false;  ///< held at some step of this episode (Meta-World's success)
  bool done = false;          ///< max_steps reached
};

class Task;

/// One Meta-World-like task in MuJoCo 2.2: our own MJCF scene (table, the task's object, a
/// floating two-finger hand driven by a mocap weld, cameras "left", "top", "close"), a seeded
/// randomised reset, the 4-D action (dx, dy, dz, gripper in [-1, 1]; 1 cm per unit per env
/// step, clipped to the hand box), the sparse success test and a scripted expert.
/// Not thread-safe; one instance per thread. Throws InvalidArgument for an unknown task.
class SimEnv {
 public:
  SimEnv(const std::string& task_name, SimOptions options = {});
  ~SimEnv();
  SimEnv(const SimEnv&) = delete;
  SimEnv& operator=(const SimEnv&) = delete;

  /// Starts an episode: object positions drawn from the task's ranges with `seed`.
  void Reset(uint64_t seed);
  /// Applies `action` (clipped to [-1, 1]); throws InvalidArgument on NaN/Inf or a size other
  /// than 4. Runs action_repeat env steps.
  StepResult Step(const std::array<double, 4>& action);
  /// The scripted expert's action for the current state.
  std::array<double, 4> ExpertAction() const;

  /// The success test now (Meta-World's threshold for the task).
  bool success() const;
  bool ever_success() const { return ever_success_; }
  int step() const { return step_; }
  int first_success_step() const { return first_success_step_; }  ///< -1 if none yet
  bool done() const { return step_ >= options_.max_steps; }

  /// Low-dimensional state: hand xyz (3), gripper opening in [0, 1] (1), object xyz (3),
  /// task joint position (1), goal xyz (3): 11 values.
  std::vector<double> State() const;
  /// The dense hand-written reward of the current state, in [0, 10] (ShapedReward in
  /// sim_bridge/tasks/shaped_reward.h: reach, then object progress, 10 on success).
  double ShapedReward() const;

  const std::string& task_name() const;
  /// The paper's instruction for the task, e.g. "Open a drawer."
  const std::string& text() const;
  const SimOptions& options() const { return options_; }
  uint64_t seed() const { return seed_; }

  /// The MuJoCo model and data, for rendering (the renderer reads them, never writes).
  const mjModel_* model() const { return model_.get(); }
  const mjData_* data() const { return data_.get(); }

  /// The complete MJCF of the task's scene (what the env loads).
  static std::string SceneXml(const std::string& task_name);

 private:
  void EnvStep(const std::array<double, 4>& action);
  // Holds the mocap at `pos` with the fingers open for `steps` env steps (the hand reset).
  void SettleHand(const std::array<double, 3>& pos, int steps);
  // The midpoint of the two fingertip sites (world metres).
  std::array<double, 3> Tcp() const;

  SimOptions options_;
  std::unique_ptr<Task> task_;
  std::unique_ptr<mjModel_, void (*)(mjModel_*)> model_;  // mj_deleteModel
  std::unique_ptr<mjData_, void (*)(mjData_*)> data_;     // mj_deleteData
  uint64_t seed_ = 0;
  int step_ = 0;
  bool ever_success_ = false;
  int first_success_step_ = -1;
  std::array<double, 3> shaped_tcp0_{};  // fingertip centre at reset (ShapedReward)
  std::array<double, 3> shaped_obj0_{};  // object point at reset
  int hand_body_ = -1;                   // body "hand"
  int hand_qpos_adr_ = -1;               // its free joint in qpos (pos 3, quat 4)
  int mocap_index_ = -1;                 // body "mocap" in mocap_pos/mocap_quat
  int right_tip_site_ = -1;              // site "rightEndEffector"
  int left_tip_site_ = -1;               // site "leftEndEffector"
};

/// The eleven task names, in the paper's order.
std::vector<std::string> TaskNames();

}  // namespace tevir::sim
