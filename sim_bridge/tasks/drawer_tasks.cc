// drawer-open and drawer-close: a drawer sliding in a fixed case, with a bar handle.
#include <cmath>
#include <sstream>

#include "sim_bridge/tasks/scene_xml.h"
#include "sim_bridge/tasks/task.h"

namespace tevir::sim {
namespace {

// Drawer travel (m). Meta-World's 0.16 puts its success test (error <= 0.03 to a goal 0.19 m
// out) exactly at the limit; 0.18 m of travel to a stiff stop makes the fully open drawer pass
// with 0.01 m to spare.
constexpr double kDrawerTravel = 0.18;

// The blue case (open towards the robot), the red-fronted drawer on a slide along +y (negative
// = pulled out) and a yellow bar handle. Sites: "handle_open" = Meta-World's drawer-open point
// (0.01 m in front of the bar), "handle_close" the drawer-close one (0.05 m higher).
std::string DrawerXml() {
  std::ostringstream x;
  x << "<body name=\"drawer\" pos=\"0 0.9 0\" childclass=\"obj\">\n"
    << "<body name=\"drawercase_link\" pos=\"0 0 0.084\">\n";
  for (double sx : {-0.11, 0.11}) {
    x << Geom("box", {sx, 0, 0}, {0.008, 0.1, 0.084}, colour::kBlue);
  }
  x << Geom("box", {0, 0.092, 0}, {0.102, 0.008, 0.084}, colour::kBlue)
    << Geom("box", {0, 0, -0.076}, {0.102, 0.1, 0.008}, colour::kBlue)
    << Geom("box", {0, 0, 0.076}, {0.102, 0.1, 0.008}, colour::kBlue)
    << "<body name=\"drawer_link\" pos=\"0 -0.01 0.006\">\n"
       "<inertial pos=\"0 0 -0.02\" mass=\"0.38\" diaginertia=\"0.002 0.002 0.002\"/>\n"
       "<joint name=\"goal_slidey\" type=\"slide\" axis=\"0 1 0\" range=\""
    << Nums({-kDrawerTravel, 0}) << "\"/>\n"
    << Geom("box", {0, 0, -0.055}, {0.09, 0.09, 0.005}, colour::kWhite)
    << Geom("box", {-0.095, 0, -0.01}, {0.005, 0.09, 0.05}, colour::kWhite)
    << Geom("box", {0.095, 0, -0.01}, {0.005, 0.09, 0.05}, colour::kWhite)
    << Geom("box", {0, 0.085, -0.01}, {0.09, 0.005, 0.05}, colour::kWhite)
    << Geom("box", {0, -0.095, -0.005}, {0.1, 0.005, 0.06}, colour::kRed)
    << Geom("capsule", {0, -0.15, 0}, {0.009, 0.05}, colour::kYellow, "zaxis=\"1 0 0\"")
    << Geom("capsule", {-0.05, -0.125, 0}, {0.009, 0.025}, colour::kYellow, "zaxis=\"0 1 0\"")
    << Geom("capsule", {0.05, -0.125, 0}, {0.009, 0.025}, colour::kYellow, "zaxis=\"0 1 0\"")
    << Site("handle_open", {0, -0.16, 0}) << Site("handle_close", {0, -0.16, 0.05})
    << "</body>\n</body>\n</body>\n";
  return x.str();
}

class DrawerOpen : public Task {
 public:
  DrawerOpen()
      : Task({"drawer-open",
              "Open a drawer.",
              "drawer",
              "goal_slidey",
              "handle_open",
              {0, 0.6, 0.2},
              {-0.1, 0.9, 0.0},
              {0.1, 0.9, 0.0},
              0.0}) {}

  std::string ObjectsXml() const override { return DrawerXml(); }
  Vec3 GoalPos(const mjModel* /*m*/, const mjData* d) const override {
    return RootPos(d) + Vec3{0, -0.36, 0.09};
  }
  bool Success(const mjModel* m, const mjData* d) const override {
    return Norm(ObjectPos(m, d) - GoalPos(m, d)) <= 0.03;
  }
  // Above the handle, down with open fingers straddling the bar (slowly), then pull hard.
  Action Expert(const mjModel* m, const mjData* d) const override {
    const Vec3 hand = HandPos(d);
    const Vec3 a = ObjectPos(m, d) + Vec3{0, 0, -0.02};
    if (Norm(hand - a, 2) > 0.06) return MoveToward(hand, a + Vec3{0, 0, 0.3}, 4, -1.0);
    if (std::abs(hand[2] - a[2]) > 0.04) return MoveToward(hand, a, 4, -1.0);
    return MoveToward(hand, a + Vec3{0, -0.06, 0}, 50, -1.0);
  }
};

class DrawerClose : public Task {
 public:
  DrawerClose()
      : Task({"drawer-close",
              "Close a drawer.",
              "drawer",
              "goal_slidey",
              "handle_close",
              {0, 0.6, 0.2},
              {-0.1, 0.9, 0.0},
              {0.1, 0.9, 0.0},
              -0.15}) {}

  std::string ObjectsXml() const override { return DrawerXml(); }
  Vec3 GoalPos(const mjModel* /*m*/, const mjData* d) const override {
    return RootPos(d) + Vec3{0, -0.16, 0.09};
  }
  // Meta-World reads TARGET_RADIUS (0.05) + 0.015 here, not the class's 0.04: 0.065.
  bool Success(const mjModel* m, const mjData* d) const override {
    return Norm(ObjectPos(m, d) - GoalPos(m, d)) <= 0.065;
  }
  // If beyond the handle, go up and come round in front of it; descend there; push it in.
  Action Expert(const mjModel* m, const mjData* d) const override {
    const Vec3 hand = HandPos(d);
    const Vec3 a = ObjectPos(m, d) + Vec3{0, 0, -0.02};
    Vec3 to = a;
    if (hand[1] > a[1]) {
      to = hand[2] < a[2] + 0.23 ? Vec3{hand[0], hand[1], a[2] + 0.5} : a + Vec3{0, -0.075, 0.23};
    } else if (std::abs(hand[2] - a[2]) > 0.04) {
      to = a + Vec3{0, -0.075, 0};
    }
    return MoveToward(hand, to, 25, 1.0);
  }
};

}  // namespace

std::unique_ptr<Task> MakeDrawerOpen() { return std::make_unique<DrawerOpen>(); }
std::unique_ptr<Task> MakeDrawerClose() { return std::make_unique<DrawerClose>(); }

}  // namespace tevir::sim
