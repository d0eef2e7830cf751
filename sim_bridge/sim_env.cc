#include "sim_bridge/sim_env.h"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

#include "base/check.h"
#include "sim_bridge/mujoco_error.h"
#include "sim_bridge/tasks/shaped_reward.h"
#include "sim_bridge/tasks/task.h"

namespace tevir::sim {
namespace {

constexpr int kFrameSkip = 5;          // physics steps per env step (5 × 2.5 ms)
constexpr double kActionScale = 0.01;  // m of mocap motion per unit action per env step
constexpr int kHandResetSteps = 50;    // env steps of the hand reset
constexpr double kHandLow[3] = {-0.5, 0.40, 0.05};
constexpr double kHandHigh[3] = {0.5, 1.0, 0.5};
constexpr double kHandQuat[4] = {0.70710678118654752, 0, 0.70710678118654752, 0};  // fingers down
constexpr double kFingerGapOpen = 0.1;  // m between the fingertip sites when open

// Loads MJCF text through a one-file virtual file system.
mjModel* LoadModelFromString(const std::string& xml) {
  struct VfsDeleter {
    void operator()(mjVFS* vfs) const {
      mj_deleteVFS(vfs);
      delete vfs;
    }
  };
  std::unique_ptr<mjVFS, VfsDeleter> vfs(new mjVFS);
  mj_defaultVFS(vfs.get());
  const char* kFile = "scene.xml";
  TEVIR_DEMAND(mj_makeEmptyFileVFS(vfs.get(), kFile, static_cast<int>(xml.size())) == 0);
  const int index = mj_findFileVFS(vfs.get(), kFile);
  TEVIR_DEMAND(index >= 0);
  std::memcpy(vfs->filedata[index], xml.data(), xml.size());
  char error[1024] = "";
  mjModel* model = mj_loadXML(kFile, vfs.get(), error, sizeof(error));
  if (model == nullptr) throw MujocoError(std::string("cannot load the scene: ") + error);
  return model;
}

// FNV-1a of the task name: a stable (platform-independent) part of the reset seed.
uint32_t NameHash(const std::string& name) {
  uint32_t h = 2166136261u;
  for (unsigned char c : name) {
    h ^= c;
    h *= 16777619u;
  }
  return h;
}

int CheckedId(const mjModel* m, mjtObj type, const char* name) {
  const int id = mj_name2id(m, type, name);
  TEVIR_DEMAND(id >= 0);
  return id;
}

std::unique_ptr<Task> TaskOrThrow(const std::string& task_name) {
  std::unique_ptr<Task> task = MakeTask(task_name);
  TEVIR_THROW_UNLESS(task != nullptr, "unknown task '", task_name, "'");
  return task;
}

}  // namespace

SimEnv::SimEnv(const std::string& task_name, SimOptions options)
    : options_(options),
      task_(TaskOrThrow(task_name)),
      model_(nullptr, mj_deleteModel),
      data_(nullptr, mj_deleteData) {
  TEVIR_THROW_UNLESS(options.action_repeat >= 1, "action_repeat must be >= 1, got ",
                     options.action_repeat);
  TEVIR_THROW_UNLESS(options.max_steps >= 1, "max_steps must be >= 1, got ", options.max_steps);
  InstallMujocoHooks();
  model_.reset(LoadModelFromString(task_->SceneXml()));
  data_.reset(mj_makeData(model_.get()));
  mjModel* m = model_.get();

  // The weld holds the hand at the mocap pose itself: identity relative pose (MuJoCo 2.2 layout:
  // anchor 3, relpos 3, relquat 4, torquescale 1), not the pose computed from qpos0.
  const int weld = CheckedId(m, mjOBJ_EQUALITY, "mocap_weld");
  const mjtNum identity[mjNEQDATA] = {0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1};
  std::copy(identity, identity + mjNEQDATA, m->eq_data + weld * mjNEQDATA);

  hand_body_ = CheckedId(m, mjOBJ_BODY, "hand");
  hand_qpos_adr_ = m->jnt_qposadr[m->body_jntadr[hand_body_]];
  mocap_index_ = m->body_mocapid[CheckedId(m, mjOBJ_BODY, "mocap")];
  TEVIR_DEMAND(mocap_index_ >= 0);
  right_tip_site_ = CheckedId(m, mjOBJ_SITE, "rightEndEffector");
  left_tip_site_ = CheckedId(m, mjOBJ_SITE, "leftEndEffector");
  task_->Bind(m);
  Reset(0);
}

SimEnv::~SimEnv() = default;

void SimEnv::Reset(uint64_t seed) {
  mjModel* m = model_.get();
  mjData* d = data_.get();
  seed_ = seed;
  step_ = 0;
  ever_success_ = false;
  first_success_step_ = -1;

  std::seed_seq seq{static_cast<uint32_t>(seed), static_cast<uint32_t>(seed >> 32),
                    NameHash(task_->ResetKey())};
  std::mt19937_64 rng(seq);
  mj_resetData(m, d);
  task_->Randomize(m, d, rng);

  // Hand: put it at its start pose, then let it (and everything else) settle there.
  const std::array<double, 3>& start = task_->hand_init();
  std::copy(start.begin(), start.end(), d->qpos + hand_qpos_adr_);
  std::copy(kHandQuat, kHandQuat + 4, d->qpos + hand_qpos_adr_ + 3);
  SettleHand(start, kHandResetSteps);
  mj_forward(m, d);
  shaped_tcp0_ = Tcp();
  shaped_obj0_ = task_->ObjectPos(m, d);
}

std::array<double, 3> SimEnv::Tcp() const {
  const mjData* d = data_.get();
  const double* r = d->site_xpos + 3 * right_tip_site_;
  const double* l = d->site_xpos + 3 * left_tip_site_;
  return {0.5 * (r[0] + l[0]), 0.5 * (r[1] + l[1]), 0.5 * (r[2] + l[2])};
}

double SimEnv::ShapedReward() const {
  const mjModel* m = model_.get();
  const mjData* d = data_.get();
  return sim::ShapedReward(Tcp(), task_->ObjectPos(m, d), task_->GoalPos(m, d),
                           {shaped_tcp0_, shaped_obj0_}, success());
}

void SimEnv::SettleHand(const std::array<double, 3>& pos, int steps) {
  mjModel* m = model_.get();
  mjData* d = data_.get();
  for (int i = 0; i < steps; ++i) {
    std::copy(pos.begin(), pos.end(), d->mocap_pos + 3 * mocap_index_);
    std::copy(kHandQuat, kHandQuat + 4, d->mocap_quat + 4 * mocap_index_);
    d->ctrl[0] = -1.0;  // open
    d->ctrl[1] = 1.0;
    for (int k = 0; k < kFrameSkip; ++k) mj_step(m, d);
  }
}

StepResult SimEnv::Step(const std::array<double, 4>& action) {
  for (size_t i = 0; i < action.size(); ++i) {
    TEVIR_THROW_UNLESS(std::isfinite(action[i]), "action[", i, "] is not finite: ", action[i]);
  }
  std::array<double, 4> clipped;
  for (size_t i = 0; i < action.size(); ++i) clipped[i] = std::clamp(action[i], -1.0, 1.0);
  ++step_;
  // Success is checked after every env step of the repeat (as Meta-World checks every step).
  for (int r = 0; r < options_.action_repeat; ++r) {
    EnvStep(clipped);
    if (!ever_success_ && success()) {
      ever_success_ = true;
      first_success_step_ = step_;
    }
  }
  return {success(), ever_success_, done()};
}

void SimEnv::EnvStep(const std::array<double, 4>& action) {
  mjModel* m = model_.get();
  mjData* d = data_.get();
  double* mocap = d->mocap_pos + 3 * mocap_index_;
  for (int i = 0; i < 3; ++i) {
    mocap[i] = std::clamp(mocap[i] + kActionScale * action[i], kHandLow[i], kHandHigh[i]);
  }
  std::copy(kHandQuat, kHandQuat + 4, d->mocap_quat + 4 * mocap_index_);
  d->ctrl[0] = action[3];  // +1 closes both fingers
  d->ctrl[1] = -action[3];
  for (int k = 0; k < kFrameSkip; ++k) mj_step(m, d);
  if (d->warning[mjWARN_BADQACC].number > 0 || d->warning[mjWARN_BADQPOS].number > 0) {
    throw MujocoError("the simulation diverged (bad qpos/qacc); reset the env");
  }
}

std::array<double, 4> SimEnv::ExpertAction() const {
  return task_->Expert(model_.get(), data_.get());
}

bool SimEnv::success() const { return task_->Success(model_.get(), data_.get()); }

std::vector<double> SimEnv::State() const {
  const mjModel* m = model_.get();
  const mjData* d = data_.get();
  std::vector<double> state;
  state.reserve(11);
  const double* hand = d->xpos + 3 * hand_body_;
  state.insert(state.end(), hand, hand + 3);
  const double* r = d->site_xpos + 3 * right_tip_site_;
  const double* l = d->site_xpos + 3 * left_tip_site_;
  const double gap = std::sqrt((r[0] - l[0]) * (r[0] - l[0]) + (r[1] - l[1]) * (r[1] - l[1]) +
                               (r[2] - l[2]) * (r[2] - l[2]));
  state.push_back(std::clamp(gap / kFingerGapOpen, 0.0, 1.0));
  const Vec3 obj = task_->ObjectPos(m, d);
  state.insert(state.end(), obj.begin(), obj.end());
  state.push_back(task_->JointPos(d));
  const Vec3 goal = task_->GoalPos(m, d);
  state.insert(state.end(), goal.begin(), goal.end());
  return state;
}

const std::string& SimEnv::task_name() const { return task_->name(); }

const std::string& SimEnv::text() const { return task_->text(); }

std::string SimEnv::SceneXml(const std::string& task_name) {
  return TaskOrThrow(task_name)->SceneXml();
}

std::vector<std::string> TaskNames() { return AllTaskNames(); }

}  // namespace tevir::sim
