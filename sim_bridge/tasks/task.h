#pragma once

#include <mujoco/mujoco.h>

#include <array>
#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

namespace tevir::sim {

using Vec3 = std::array<double, 3>;
using Action = std::array<double, 4>;

/// Uniform double in [lo, hi] from the top 53 bits of one draw; the same on every platform
/// (unlike std::uniform_real_distribution, whose algorithm is implementation-defined).
double Uniform(std::mt19937_64& rng, double lo, double hi);

/// One task: its objects (MJCF), the randomised reset of those objects, the
/// point the success test and the state read (`ObjectPos`), the goal, the success test and the
/// scripted expert. A Task holds names and, after Bind, the model's ids; it never owns the model.
class Task {
 public:
  virtual ~Task() = default;

  const std::string& name() const { return config_.name; }
  const std::string& text() const { return config_.text; }
  /// Where the hand (body origin) starts, world metres.
  const Vec3& hand_init() const { return config_.hand_init; }

  /// The task's bodies as MJCF <worldbody> children (the shared scene is added around them).
  virtual std::string ObjectsXml() const = 0;
  /// The complete scene (shared world, hand, cameras, this task's objects).
  std::string SceneXml() const;
  /// The name that, with the seed, seeds the reset's draws: the task's own, or its shared
  /// scene's, so that every task of a shared scene resets alike.
  virtual std::string ResetKey() const { return name(); }

  /// Resolves the names this task uses into ids of `m`; throws InternalError if one is absent.
  virtual void Bind(const mjModel* m);
  /// Draws the root body's position from the task's range, writes it to m->body_pos and sets
  /// the task joint (and any other object state) in d->qpos. Call after mj_resetData.
  virtual void Randomize(mjModel* m, mjData* d, std::mt19937_64& rng) const;

  /// The object point of the state and the success test (world metres).
  virtual Vec3 ObjectPos(const mjModel* m, const mjData* d) const;
  /// The goal point (world metres).
  virtual Vec3 GoalPos(const mjModel* m, const mjData* d) const = 0;
  /// The task joint's position (m or rad).
  double JointPos(const mjData* d) const;
  /// Index of the task joint in qpos.
  int joint_qpos_adr() const { return joint_qpos_adr_; }
  /// Meta-World's success test for this task.
  virtual bool Success(const mjModel* m, const mjData* d) const = 0;
  /// The scripted expert's action (dx, dy, dz, grip), each in [-1, 1].
  virtual Action Expert(const mjModel* m, const mjData* d) const = 0;

  struct Config {
    std::string name;
    std::string text;
    std::string root_body;  ///< the body whose position is randomised
    std::string joint;      ///< the task's one joint
    std::string obj_site;   ///< the site ObjectPos reads
    Vec3 hand_init;
    Vec3 pos_low;  ///< randomisation range of the root body (world metres)
    Vec3 pos_high;
    double joint_init = 0.0;  ///< the task joint at reset
  };
  const Config& config() const { return config_; }

 protected:
  explicit Task(Config config);

  /// World position of the root body / of a site / of the hand body origin.
  Vec3 RootPos(const mjData* d) const;
  static Vec3 SitePos(const mjData* d, int site);
  Vec3 HandPos(const mjData* d) const;
  /// Id of a named object in `m` (throws InternalError if missing).
  static int Id(const mjModel* m, mjtObj type, const std::string& name);

  int root_body_ = -1;
  int joint_ = -1;
  int obj_site_ = -1;
  int hand_body_ = -1;
  int joint_qpos_adr_ = -1;

 private:
  Config config_;
};

/// Meta-World's move(): p × (to − from), each component clipped to [-1, 1], with the grip.
Action MoveToward(const Vec3& from, const Vec3& to, double p, double grip);

Vec3 operator+(const Vec3& a, const Vec3& b);
Vec3 operator-(const Vec3& a, const Vec3& b);
/// Euclidean norm of a, over its first `dims` components (2 for an xy distance).
double Norm(const Vec3& a, int dims = 3);

/// The eleven single-scene tasks, in the paper's order.
const std::vector<std::string>& SingleSceneTaskNames();
/// The tasks of the shared scenes (shared_scenes.cc), scene by scene: "desk-a-drawer-open" is
/// drawer-open in scene desk-a, which also holds a window and a button.
const std::vector<std::string>& SharedSceneTaskNames();
/// Every task: the eleven single-scene ones, then the shared-scene ones.
const std::vector<std::string>& AllTaskNames();
/// The shared scene a task belongs to ("desk-a"), or "" for a single-scene task.
std::string SharedSceneOf(const std::string& task);
/// The tasks of a shared scene, in its order (empty for an unknown scene).
std::vector<std::string> SceneTasks(const std::string& scene);
/// The single-scene task whose skill and instruction a task has: "drawer-open" for
/// "desk-a-drawer-open", the task itself for a single-scene task.
std::string TaskSkill(const std::string& task);
/// A new task by name, or nullptr if the name is unknown.
std::unique_ptr<Task> MakeTask(const std::string& name);
/// The tasks of a command-line list: "all" (every task, single-scene ones first), "single"
/// (the eleven), "shared" (the shared-scene ones) or names separated by commas. Throws
/// InvalidArgument naming an unknown task and listing the known ones, or when the list is empty.
std::vector<std::string> ParseTaskList(const std::string& spec);

// One factory per task (defined in the family files).
std::unique_ptr<Task> MakeButtonPressTopdown();
std::unique_ptr<Task> MakeButtonPress();
std::unique_ptr<Task> MakeCoffeeButton();
std::unique_ptr<Task> MakeDoorClose();
std::unique_ptr<Task> MakeDoorOpen();
std::unique_ptr<Task> MakeDrawerClose();
std::unique_ptr<Task> MakeDrawerOpen();
std::unique_ptr<Task> MakeHandlePressSide();
std::unique_ptr<Task> MakeHandlePress();
std::unique_ptr<Task> MakeWindowClose();
std::unique_ptr<Task> MakeWindowOpen();
/// A shared-scene task by name, or nullptr (shared_scenes.cc).
std::unique_ptr<Task> MakeSharedSceneTask(const std::string& name);

}  // namespace tevir::sim
