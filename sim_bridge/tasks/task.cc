#include "sim_bridge/tasks/task.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "base/check.h"
#include "reward_server/core/string_list.h"
#include "sim_bridge/tasks/scene_xml.h"

namespace tevir::sim {

double Uniform(std::mt19937_64& rng, double lo, double hi) {
  const double unit = static_cast<double>(rng() >> 11) * 0x1.0p-53;  // [0, 1)
  return lo + (hi - lo) * unit;
}

Task::Task(Config config) : config_(std::move(config)) {}

std::string Task::SceneXml() const { return BuildSceneXml(name(), ObjectsXml()); }

int Task::Id(const mjModel* m, mjtObj type, const std::string& name) {
  const int id = mj_name2id(m, type, name.c_str());
  if (id < 0) {
    throw InternalError("task scene lacks '" + name + "'");
  }
  return id;
}

void Task::Bind(const mjModel* m) {
  root_body_ = Id(m, mjOBJ_BODY, config_.root_body);
  joint_ = Id(m, mjOBJ_JOINT, config_.joint);
  obj_site_ = Id(m, mjOBJ_SITE, config_.obj_site);
  hand_body_ = Id(m, mjOBJ_BODY, "hand");
  joint_qpos_adr_ = m->jnt_qposadr[joint_];
}

void Task::Randomize(mjModel* m, mjData* d, std::mt19937_64& rng) const {
  // x, y, z in that order, so a fixed coordinate (lo == hi) still consumes one draw.
  for (int i = 0; i < 3; ++i) {
    m->body_pos[3 * root_body_ + i] = Uniform(rng, config_.pos_low[i], config_.pos_high[i]);
  }
  d->qpos[joint_qpos_adr_] = config_.joint_init;
}

Vec3 Task::ObjectPos(const mjModel* /*m*/, const mjData* d) const { return SitePos(d, obj_site_); }

double Task::JointPos(const mjData* d) const {
  // The task joints are slides or hinges: one qpos each.
  return d->qpos[joint_qpos_adr_];
}

Vec3 Task::RootPos(const mjData* d) const {
  const double* p = d->xpos + 3 * root_body_;
  return {p[0], p[1], p[2]};
}

Vec3 Task::SitePos(const mjData* d, int site) {
  const double* p = d->site_xpos + 3 * site;
  return {p[0], p[1], p[2]};
}

Vec3 Task::HandPos(const mjData* d) const {
  const double* p = d->xpos + 3 * hand_body_;
  return {p[0], p[1], p[2]};
}

Action MoveToward(const Vec3& from, const Vec3& to, double p, double grip) {
  Action a{};
  for (int i = 0; i < 3; ++i) a[i] = std::clamp(p * (to[i] - from[i]), -1.0, 1.0);
  a[3] = std::clamp(grip, -1.0, 1.0);
  return a;
}

Vec3 operator+(const Vec3& a, const Vec3& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
Vec3 operator-(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }

double Norm(const Vec3& a, int dims) {
  double s = 0.0;
  for (int i = 0; i < dims; ++i) s += a[i] * a[i];
  return std::sqrt(s);
}

const std::vector<std::string>& SingleSceneTaskNames() {
  static const std::vector<std::string> kNames = {
      "button-press-topdown", "button-press", "coffee-button",     "door-close",   "door-open",
      "drawer-close",         "drawer-open",  "handle-press-side", "handle-press", "window-close",
      "window-open"};
  return kNames;
}

const std::vector<std::string>& AllTaskNames() {
  static const std::vector<std::string> kNames = [] {
    std::vector<std::string> names = SingleSceneTaskNames();
    const std::vector<std::string>& shared = SharedSceneTaskNames();
    names.insert(names.end(), shared.begin(), shared.end());
    return names;
  }();
  return kNames;
}

std::vector<std::string> ParseTaskList(const std::string& spec) {
  const std::vector<std::string>& known = AllTaskNames();
  if (spec == "all") return known;
  if (spec == "single") return SingleSceneTaskNames();
  if (spec == "shared") return SharedSceneTaskNames();
  std::vector<std::string> out;
  for (const std::string& name : SplitList(spec)) {
    if (std::find(known.begin(), known.end(), name) == known.end()) {
      std::string names;
      for (const std::string& k : known) names += (names.empty() ? "" : ", ") + k;
      TEVIR_THROW_UNLESS(false, "unknown task '", name, "' (known: all, single, shared, or ", names,
                         ")");
    }
    out.push_back(name);
  }
  TEVIR_THROW_UNLESS(!out.empty(), "no task given");
  return out;
}

std::unique_ptr<Task> MakeTask(const std::string& name) {
  using Factory = std::unique_ptr<Task> (*)();
  static const std::pair<const char*, Factory> kFactories[] = {
      {"button-press-topdown", MakeButtonPressTopdown},
      {"button-press", MakeButtonPress},
      {"coffee-button", MakeCoffeeButton},
      {"door-close", MakeDoorClose},
      {"door-open", MakeDoorOpen},
      {"drawer-close", MakeDrawerClose},
      {"drawer-open", MakeDrawerOpen},
      {"handle-press-side", MakeHandlePressSide},
      {"handle-press", MakeHandlePress},
      {"window-close", MakeWindowClose},
      {"window-open", MakeWindowOpen},
  };
  for (const auto& [task_name, factory] : kFactories) {
    if (name == task_name) return factory();
  }
  return MakeSharedSceneTask(name);
}

}  // namespace tevir::sim
