// door-open and door-close: a hinged door on a safe, with a pull handle.
#include <cmath>
#include <numbers>
#include <sstream>

#include "sim_bridge/tasks/scene_xml.h"
#include "sim_bridge/tasks/task.h"

namespace tevir::sim {
namespace {

// The safe (purple frame), the green door panel on a hinge at its left front corner (axis +z,
// negative angles swing it open towards the robot) and an orange pull handle: a post and a grip
// bar along the panel. Site "handle" is Meta-World's handle point, 0.3907 m from the hinge.
std::string DoorXml() {
  std::ostringstream x;
  x << "<body name=\"door\" pos=\"0.05 0.9 0.15\" childclass=\"obj\">\n";
  for (double sx : {-0.204, 0.204}) {
    x << Geom("box", {sx, 0, 0}, {0.016, 0.106, 0.15}, colour::kPurple);
  }
  for (double sz : {-0.138, 0.138}) {
    x << Geom("box", {0, 0, sz}, {0.188, 0.106, 0.012}, colour::kPurple);
  }
  x << Geom("box", {0, 0.094, 0}, {0.188, 0.012, 0.126}, colour::kPurple)
    << "<body name=\"door_link\" pos=\"-0.185 -0.1 0\">\n"
       "<inertial pos=\"0.185 0 0\" mass=\"2\" diaginertia=\"0.01 0.03 0.022\"/>\n"
       "<joint name=\"doorjoint\" type=\"hinge\" axis=\"0 0 1\" range=\"-2 0\"/>\n"
    << Geom("box", {0.185, 0, 0}, {0.18, 0.01, 0.123}, colour::kGreen)
    << Geom("cylinder", {0.33, -0.065, 0}, {0.01, 0.055}, colour::kOrange, "zaxis=\"0 1 0\"")
    << Geom("cylinder", {0.38, -0.12, 0}, {0.019, 0.075}, colour::kOrange, "zaxis=\"1 0 0\"")
    << Site("handle", {0.3757, -0.1071, 0}) << "</body>\n"
    << "</body>\n";
  return x.str();
}

class DoorTask : public Task {
 public:
  using Task::Task;
  std::string ObjectsXml() const override { return DoorXml(); }
};

class DoorOpen : public DoorTask {
 public:
  DoorOpen()
      : DoorTask({"door-open",
                  "Open a door.",
                  "door",
                  "doorjoint",
                  "handle",
                  {0, 0.6, 0.2},
                  {0.0, 0.85, 0.15},
                  {0.1, 0.95, 0.15},
                  0.0}) {}

  Vec3 GoalPos(const mjModel* /*m*/, const mjData* d) const override {
    return RootPos(d) + Vec3{-0.3, -0.45, 0};
  }
  bool Success(const mjModel* m, const mjData* d) const override {
    return std::abs(ObjectPos(m, d)[0] - GoalPos(m, d)[0]) <= 0.08;
  }
  // Above the bar, down beside it (between bar and panel), then chase a point 6 cm to its left:
  // the closed fingers hook the bar and drag the door open. Unlike Meta-World's policy, the
  // hand descends only once it is over the grasp point (within 3 cm): a diagonal descent can
  // land the fingers on the handle's post.
  Action Expert(const mjModel* m, const mjData* d) const override {
    const Vec3 hand = HandPos(d);
    const Vec3 h = ObjectPos(m, d) - Vec3{0.05, 0, 0};
    const Vec3 grasp = h + Vec3{0.06, 0.02, 0};
    Vec3 to = h;
    if (Norm(hand - h, 2) > 0.12) {
      to = grasp + Vec3{0, 0, 0.2};
    } else if (std::abs(hand[2] - h[2]) > 0.04) {
      to = Norm(hand - grasp, 2) > 0.03 ? grasp + Vec3{0, 0, 0.2} : grasp;
    }
    return MoveToward(hand, to, 25, 1.0);
  }
};

class DoorClose : public DoorTask {
 public:
  DoorClose()
      : DoorTask({"door-close",
                  "Close a door.",
                  "door",
                  "doorjoint",
                  "handle",
                  {-0.5, 0.6, 0.2},
                  {0.0, 0.85, 0.15},
                  {0.1, 0.95, 0.15},
                  -std::numbers::pi / 2}) {}

  Vec3 GoalPos(const mjModel* /*m*/, const mjData* d) const override {
    return RootPos(d) + Vec3{0.2, -0.2, 0};
  }
  bool Success(const mjModel* m, const mjData* d) const override {
    return Norm(ObjectPos(m, d) - GoalPos(m, d)) <= 0.08;
  }
  // Straight to the goal: the sweep from the far left hits the open panel and swings it shut.
  Action Expert(const mjModel* m, const mjData* d) const override {
    return MoveToward(HandPos(d), GoalPos(m, d), 25, 1.0);
  }
};

}  // namespace

std::unique_ptr<Task> MakeDoorOpen() { return std::make_unique<DoorOpen>(); }
std::unique_ptr<Task> MakeDoorClose() { return std::make_unique<DoorClose>(); }

}  // namespace tevir::sim
