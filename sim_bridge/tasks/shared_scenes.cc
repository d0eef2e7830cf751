// The shared scenes: several objects on one table, so that the first frame no longer names the
// task and only the instruction says which object to work on (docs/tasks.md, "Shared scenes").
//
// A shared-scene task is a single-scene task (its success test, goal, state point and scripted
// expert, all of which read positions from the model) moved into a scene that also holds the
// other objects. Every task of a scene resets to the same state for the same seed: the objects'
// positions are drawn in the scene's order, whatever the task, and each object starts in the
// scene's state (desk-a: drawer shut, window open; desk-b: drawer out, window shut).
#include <algorithm>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "base/check.h"
#include "sim_bridge/tasks/task.h"

namespace tevir::sim {
namespace {

// One object of a shared scene: the single-scene task that supplies its MJCF (and names its root
// body and joint), the range the scene draws the root body's position from (world metres) and
// the object's joint at reset.
struct Slot {
  const char* source;
  Vec3 low;
  Vec3 high;
  double joint;
};

struct SceneSpec {
  const char* name;
  /// Where every task of the scene starts the hand.
  Vec3 hand_init;
  std::vector<Slot> slots;
  /// The single-scene tasks this scene poses, one per slot, in slot order.
  std::vector<const char*> tasks;
};

// The layouts keep at least 3 cm between the objects and between an object and the path of the
// other objects' experts (measured with the experts' own targets: see docs/tasks.md).
const std::vector<SceneSpec>& Scenes() {
  static const std::vector<SceneSpec> kScenes = {
      // desk-a: the drawer shut on the left, the window open at the back, the top-pressed button
      // in front on the right.
      {"desk-a",
       {0, 0.5, 0.2},
       {{"drawer-open", {-0.35, 0.9, 0.0}, {-0.31, 0.9, 0.0}, 0.0},
        {"window-close", {0.03, 0.86, 0.2}, {0.07, 0.9, 0.2}, 0.2},
        {"button-press-topdown", {0.26, 0.53, 0.115}, {0.3, 0.57, 0.115}, 0.0}},
       {"drawer-open", "window-close", "button-press-topdown"}},
      // desk-b, mirrored: the drawer pulled out on the right, the window shut at the back, the
      // front-pressed button in front on the left.
      {"desk-b",
       {0, 0.4, 0.2},
       {{"drawer-close", {0.38, 0.9, 0.0}, {0.42, 0.9, 0.0}, -0.15},
        {"window-open", {0.02, 0.86, 0.2}, {0.05, 0.9, 0.2}, 0.0},
        {"button-press", {-0.36, 0.7, 0.115}, {-0.32, 0.74, 0.115}, 0.0}},
       {"drawer-close", "window-open", "button-press"}},
  };
  return kScenes;
}

std::string SharedName(const SceneSpec& scene, const std::string& task) {
  return std::string(scene.name) + "-" + task;
}

class SharedSceneTask final : public Task {
 public:
  SharedSceneTask(const SceneSpec& scene, std::unique_ptr<Task> target)
      : Task(ConfigFor(scene, *target)), scene_(scene), target_(std::move(target)) {
    for (const Slot& slot : scene_.slots) objects_.push_back(MakeTask(slot.source));
  }

  std::string ResetKey() const override { return scene_.name; }

  std::string ObjectsXml() const override {
    std::string xml;
    for (const auto& object : objects_) xml += object->ObjectsXml();
    return xml;
  }

  void Bind(const mjModel* m) override {
    Task::Bind(m);
    target_->Bind(m);
    bodies_.clear();
    joints_.clear();
    for (const auto& object : objects_) {
      bodies_.push_back(Id(m, mjOBJ_BODY, object->config().root_body));
      joints_.push_back(m->jnt_qposadr[Id(m, mjOBJ_JOINT, object->config().joint)]);
    }
  }

  // Every object, in the scene's order, whichever the task: the same seed, the same scene.
  void Randomize(mjModel* m, mjData* d, std::mt19937_64& rng) const override {
    for (size_t i = 0; i < scene_.slots.size(); ++i) {
      const Slot& slot = scene_.slots[i];
      for (int k = 0; k < 3; ++k) {
        m->body_pos[3 * bodies_[i] + k] = Uniform(rng, slot.low[k], slot.high[k]);
      }
      d->qpos[joints_[i]] = slot.joint;
    }
  }

  Vec3 ObjectPos(const mjModel* m, const mjData* d) const override {
    return target_->ObjectPos(m, d);
  }
  Vec3 GoalPos(const mjModel* m, const mjData* d) const override { return target_->GoalPos(m, d); }
  bool Success(const mjModel* m, const mjData* d) const override { return target_->Success(m, d); }
  Action Expert(const mjModel* m, const mjData* d) const override { return target_->Expert(m, d); }

 private:
  static Config ConfigFor(const SceneSpec& scene, const Task& target) {
    Config c = target.config();
    c.name = SharedName(scene, target.name());
    c.hand_init = scene.hand_init;
    return c;
  }

  const SceneSpec& scene_;
  std::unique_ptr<Task> target_;
  std::vector<std::unique_ptr<Task>> objects_;
  std::vector<int> bodies_;
  std::vector<int> joints_;
};

}  // namespace

const std::vector<std::string>& SharedSceneTaskNames() {
  static const std::vector<std::string> kNames = [] {
    std::vector<std::string> names;
    for (const SceneSpec& scene : Scenes()) {
      for (const char* task : scene.tasks) names.push_back(SharedName(scene, task));
    }
    return names;
  }();
  return kNames;
}

namespace {

// The scene and the single-scene task of a shared-scene task's name; {nullptr, nullptr} for
// any other name.
std::pair<const SceneSpec*, const char*> Find(const std::string& task) {
  for (const SceneSpec& scene : Scenes()) {
    for (const char* t : scene.tasks) {
      if (task == SharedName(scene, t)) return {&scene, t};
    }
  }
  return {nullptr, nullptr};
}

}  // namespace

std::string SharedSceneOf(const std::string& task) {
  const auto [scene, skill] = Find(task);
  return scene ? scene->name : "";
}

std::vector<std::string> SceneTasks(const std::string& scene_name) {
  for (const SceneSpec& scene : Scenes()) {
    if (scene_name != scene.name) continue;
    std::vector<std::string> names;
    for (const char* t : scene.tasks) names.push_back(SharedName(scene, t));
    return names;
  }
  return {};
}

std::string TaskSkill(const std::string& task) {
  const auto [scene, skill] = Find(task);
  return scene ? skill : task;
}

std::unique_ptr<Task> MakeSharedSceneTask(const std::string& name) {
  const auto [scene, skill] = Find(name);
  return scene ? std::make_unique<SharedSceneTask>(*scene, MakeTask(skill)) : nullptr;
}

}  // namespace tevir::sim
