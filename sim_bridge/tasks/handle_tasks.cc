// handle-press and handle-press-side: a lever handle on a slide that is pressed down.
#include <cmath>
#include <sstream>

#include "sim_bridge/tasks/scene_xml.h"
#include "sim_bridge/tasks/task.h"

namespace tevir::sim {
namespace {

// The hand starts 5 cm higher than Meta-World's (0, 0.6, 0.2): there its fingertips (4.5 cm
// below the hand) would start inside the handle's grip for most handle-press positions.
constexpr Vec3 kHandInit = {0, 0.6, 0.25};

// A blue column with a red lever on a vertical slide (0.1 m of travel down to a stiff stop; the
// fully pressed handle is inside the success band). The lever points along the box's -y (towards
// the robot); `side` turns the box 90° about z so that it points +x (to the table centre). A
// light spring holds the unpressed lever up against gravity.
std::string HandleBoxXml(bool side) {
  std::ostringstream x;
  x << "<body name=\"box\" pos=\"" << (side ? "-0.3 0.7 0" : "0 0.85 0") << "\""
    << (side ? " euler=\"0 0 1.57079633\"" : "") << " childclass=\"obj\">\n"
    << Geom("box", {0, 0, 0.125}, {0.05, 0.05, 0.125}, colour::kBlue)
    << Geom("box", {0, 0, 0.005}, {0.08, 0.08, 0.005}, colour::kDark)
    << Site("goalPress", {0, -0.216, 0.075}) << Site("goalPull", {0, -0.216, 0.172})
    << "<body name=\"handle_link\" pos=\"0 -0.05 0.15\">\n"
       "<inertial pos=\"0 -0.1 0\" mass=\"0.05\" diaginertia=\"1e-4 1e-4 1e-4\"/>\n"
       "<joint name=\"handle_joint\" type=\"slide\" axis=\"0 0 1\" range=\"-0.1 0\" "
       "damping=\"30\" stiffness=\"10\" springref=\"0.1\"/>\n"
    << Geom("box", {0, -0.075, 0}, {0.032, 0.075, 0.011}, colour::kRed)
    << Geom("cylinder", {0, -0.166, 0}, {0.022, 0.07}, colour::kRed, "zaxis=\"1 0 0\"")
    << Site("handleStart", {0, -0.166, 0.022}) << "</body>\n"
    << "</body>\n";
  return x.str();
}

class HandlePressTask : public Task {
 public:
  using Task::Task;
  void Bind(const mjModel* m) override {
    Task::Bind(m);
    goal_ = Id(m, mjOBJ_SITE, "goalPress");
  }
  Vec3 GoalPos(const mjModel* /*m*/, const mjData* d) const override { return SitePos(d, goal_); }
  bool Success(const mjModel* m, const mjData* d) const override {
    return std::abs(ObjectPos(m, d)[2] - GoalPos(m, d)[2]) <= 0.02;
  }

 private:
  int goal_ = -1;
};

class HandlePressSide : public HandlePressTask {
 public:
  HandlePressSide()
      : HandlePressTask({"handle-press-side",
                         "Press a handle down sideways.",
                         "box",
                         "handle_joint",
                         "handleStart",
                         kHandInit,
                         {-0.35, 0.65, -0.001},
                         {-0.25, 0.75, 0.001},
                         0.0}) {}

  std::string ObjectsXml() const override { return HandleBoxXml(true); }
  // Above the grip, then straight down with closed fingers.
  Action Expert(const mjModel* m, const mjData* d) const override {
    const Vec3 hand = HandPos(d);
    const Vec3 handle = ObjectPos(m, d);
    const Vec3 to = handle + Vec3{0, 0, Norm(hand - handle, 2) > 0.02 ? 0.2 : -0.5};
    return MoveToward(hand, to, 25, 1.0);
  }
};

class HandlePress : public HandlePressTask {
 public:
  HandlePress()
      : HandlePressTask({"handle-press",
                         "Press a handle down.",
                         "box",
                         "handle_joint",
                         "handleStart",
                         kHandInit,
                         {-0.1, 0.8, -0.001},
                         {0.1, 0.9, 0.001},
                         0.0}) {}

  std::string ObjectsXml() const override { return HandleBoxXml(false); }
  // Above a point 2 cm in front of the grip, then straight down with open fingers.
  Action Expert(const mjModel* m, const mjData* d) const override {
    const Vec3 hand = HandPos(d);
    const Vec3 aim = ObjectPos(m, d) + Vec3{0, -0.02, 0};
    const Vec3 to = aim + Vec3{0, 0, Norm(hand - aim, 2) > 0.02 ? 0.2 : -0.5};
    return MoveToward(hand, to, 25, -1.0);
  }
};

}  // namespace

std::unique_ptr<Task> MakeHandlePressSide() { return std::make_unique<HandlePressSide>(); }
std::unique_ptr<Task> MakeHandlePress() { return std::make_unique<HandlePress>(); }

}  // namespace tevir::sim
