// window-open and window-close: a horizontally sliding window pane with a vertical handle.
#include <cmath>
#include <sstream>
#include <utility>

#include "sim_bridge/tasks/scene_xml.h"
#include "sim_bridge/tasks/task.h"

namespace tevir::sim {
namespace {

// Window travel (m). Meta-World's 0.2 leaves window-open's band (q >= 0.19) in the last 1 cm
// before the limit; 0.22 m to a stiff stop puts the fully open pane inside it.
constexpr double kWindowTravel = 0.22;

// A purple frame (posts, base, rails), a cyan sliding pane on the left (slide +x = open) with
// an orange handle facing the robot, and a fixed pane behind on the right.
std::string WindowXml() {
  std::ostringstream x;
  x << "<body name=\"window\" pos=\"0 0.8 0.16\" childclass=\"obj\">\n";
  for (double sx : {-0.216, 0.216}) {
    x << Geom("box", {sx, 0, 0}, {0.015, 0.03, 0.181}, colour::kPurple);
  }
  x << Geom("box", {0, 0, -0.192}, {0.25, 0.06, 0.01}, colour::kPurple);
  for (double sz : {-0.166, 0.166}) {
    x << Geom("box", {0, 0, sz}, {0.201, 0.03, 0.015}, colour::kPurple);
  }
  // The fixed pane.
  x << Geom("box", {0.1, 0.013, 0}, {0.075, 0.003, 0.13}, "0.6 0.9 1 1")
    << Geom("box", {0.025, 0.013, 0}, {0.006, 0.008, 0.151}, colour::kWhite)
    << Geom("box", {0.175, 0.013, 0}, {0.006, 0.008, 0.151}, colour::kWhite);
  // The sliding pane and its handle.
  x << "<body name=\"windowb_a\" pos=\"0 0 0\">\n"
       "<inertial pos=\"-0.105 0 0\" mass=\"0.64\" diaginertia=\"0.004 0.005 0.001\"/>\n"
       "<joint name=\"window_slide\" type=\"slide\" axis=\"1 0 0\" range=\""
    << Nums({0, kWindowTravel}) << "\"/>\n"
    << Geom("box", {-0.105, 0, 0}, {0.075, 0.003, 0.13}, colour::kCyan)
    << Geom("box", {-0.18, 0, 0}, {0.006, 0.008, 0.151}, colour::kWhite)
    << Geom("box", {-0.03, 0, 0}, {0.006, 0.008, 0.151}, colour::kWhite)
    << Geom("box", {-0.105, 0, 0.145}, {0.081, 0.008, 0.006}, colour::kWhite)
    << Geom("box", {-0.105, 0, -0.145}, {0.081, 0.008, 0.006}, colour::kWhite)
    << Geom("capsule", {-0.014, -0.095, 0}, {0.008, 0.045}, colour::kOrange)
    << Geom("capsule", {-0.014, -0.0515, 0.045}, {0.008, 0.0435}, colour::kOrange,
            "zaxis=\"0 1 0\"")
    << Geom("capsule", {-0.014, -0.0515, -0.045}, {0.008, 0.0435}, colour::kOrange,
            "zaxis=\"0 1 0\"")
    << Site("handleOpenStart", {-0.04, -0.095, 0}) << Site("handleCloseStart", {0.01, -0.095, 0})
    << "</body>\n</body>\n";
  return x.str();
}

// Both window tasks: over a point beside the handle (`side` = -1 left of it, +1 right of it),
// down, then push 10 cm the other way with closed fingers.
class WindowTask : public Task {
 public:
  WindowTask(Config config, double side) : Task(std::move(config)), side_(side) {}

  std::string ObjectsXml() const override { return WindowXml(); }
  bool Success(const mjModel* m, const mjData* d) const override {
    return std::abs(ObjectPos(m, d)[0] - GoalPos(m, d)[0]) <= 0.05;
  }
  Action Expert(const mjModel* m, const mjData* d) const override {
    const Vec3 hand = HandPos(d);
    const Vec3 w = ObjectPos(m, d) + Vec3{0.03 * side_, -0.03, -0.08};
    Vec3 to = w + Vec3{-0.1 * side_, 0, 0};
    if (Norm(hand - w, 2) > 0.04) {
      to = w + Vec3{0, 0, 0.3};
    } else if (std::abs(hand[2] - w[2]) > 0.02) {
      to = w;
    }
    return MoveToward(hand, to, 25, 1.0);
  }

 private:
  double side_;
};

class WindowOpen : public WindowTask {
 public:
  WindowOpen()
      : WindowTask({"window-open",
                    "Open a window.",
                    "window",
                    "window_slide",
                    "handleOpenStart",
                    {0, 0.4, 0.2},
                    {-0.1, 0.7, 0.16},
                    {0.1, 0.9, 0.16},
                    0.0},
                   -1.0) {}
  Vec3 GoalPos(const mjModel* /*m*/, const mjData* d) const override {
    return RootPos(d) + Vec3{0.2, 0, 0};
  }
};

class WindowClose : public WindowTask {
 public:
  WindowClose()
      : WindowTask({"window-close",
                    "Close a window.",
                    "window",
                    "window_slide",
                    "handleCloseStart",
                    {0, 0.4, 0.2},
                    {0.0, 0.75, 0.2},
                    {0.0, 0.9, 0.2},
                    0.2},
                   1.0) {}
  Vec3 GoalPos(const mjModel* /*m*/, const mjData* d) const override { return RootPos(d); }
};

}  // namespace

std::unique_ptr<Task> MakeWindowOpen() { return std::make_unique<WindowOpen>(); }
std::unique_ptr<Task> MakeWindowClose() { return std::make_unique<WindowClose>(); }

}  // namespace tevir::sim
