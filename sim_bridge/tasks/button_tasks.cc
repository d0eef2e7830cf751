// The three button tasks: button-press-topdown, button-press and coffee-button.
#include <cmath>
#include <sstream>

#include "sim_bridge/tasks/scene_xml.h"
#include "sim_bridge/tasks/task.h"

namespace tevir::sim {
namespace {

// Button travel (m). Meta-World's 0.06 range makes the 0.02 success band reachable only by
// overrunning a soft joint limit; here the button really travels 0.085 m to a stiff stop, so the
// fully pressed button (gap 0.0085 m) is inside the band.
constexpr double kButtonTravel = 0.085;

// The button box: a housing with a red push button on a spring-loaded slide. `top` puts the
// button on the housing's top face (pressed downwards), otherwise on its front face (towards
// the robot, pressed along +y).
std::string ButtonBoxXml(bool top) {
  std::ostringstream x;
  x << "<body name=\"box\" pos=\"0 0.85 0.115\" childclass=\"obj\">\n";
  if (top) {
    x << Geom("box", {0, 0, -0.015}, {0.1, 0.1, 0.1}, colour::kYellow) << Site("hole", {0, 0, 0.1});
  } else {
    x << Geom("box", {0, 0.015, -0.015}, {0.1, 0.1, 0.1}, colour::kYellow)
      << Site("hole", {0, -0.1, 0});
  }
  const std::string axis = top ? "0 0 1" : "0 -1 0";
  const std::string along = top ? "" : "zaxis=\"0 1 0\"";
  const auto at = [top](double d) -> Vec3 { return top ? Vec3{0, 0, d} : Vec3{0, -d, 0}; };
  x << "<body name=\"button\" pos=\"0 0 0\">\n"
    << "<inertial pos=\"" << Nums(at(0.15)) << "\" mass=\"0.01\" diaginertia=\"1e-4 1e-4 1e-4\"/>\n"
    << "<joint name=\"btnbox_joint\" type=\"slide\" axis=\"" << axis << "\" range=\""
    << Nums({-kButtonTravel, 0}) << "\" stiffness=\"1\" springref=\"0.3\" damping=\"1\"/>\n"
    << Geom("cylinder", at(0.122), {0.02, 0.05}, colour::kRed, along)
    << Geom("cylinder", at(0.1825), {0.043, 0.011}, colour::kRed, along)
    << Site("buttonStart", at(0.1935)) << "</body>\n"
    << "</body>\n";
  return x.str();
}

class ButtonPressTopdown : public Task {
 public:
  ButtonPressTopdown()
      : Task({"button-press-topdown",
              "Press a button from the top.",
              "box",
              "btnbox_joint",
              "buttonStart",
              {0, 0.4, 0.2},
              {-0.1, 0.8, 0.115},
              {0.1, 0.9, 0.115},
              0.0}) {}

  std::string ObjectsXml() const override { return ButtonBoxXml(true); }
  void Bind(const mjModel* m) override {
    Task::Bind(m);
    hole_ = Id(m, mjOBJ_SITE, "hole");
  }
  Vec3 GoalPos(const mjModel* /*m*/, const mjData* d) const override { return SitePos(d, hole_); }
  bool Success(const mjModel* m, const mjData* d) const override {
    return std::abs(GoalPos(m, d)[2] - ObjectPos(m, d)[2]) <= 0.02;
  }
  // Above the button, then straight down onto it with the fingers closed.
  Action Expert(const mjModel* m, const mjData* d) const override {
    const Vec3 hand = HandPos(d);
    const Vec3 button = ObjectPos(m, d);
    const Vec3 to = Norm(hand - button, 2) > 0.04 ? button + Vec3{0, 0, 0.1} : button;
    return MoveToward(hand, to, 25, 1.0);
  }

 private:
  int hole_ = -1;
};

class ButtonPress : public Task {
 public:
  ButtonPress()
      : Task({"button-press",
              "Press a button.",
              "box",
              "btnbox_joint",
              "buttonStart",
              {0, 0.4, 0.2},
              {-0.1, 0.85, 0.115},
              {0.1, 0.9, 0.115},
              0.0}) {}

  std::string ObjectsXml() const override { return ButtonBoxXml(false); }
  void Bind(const mjModel* m) override {
    Task::Bind(m);
    hole_ = Id(m, mjOBJ_SITE, "hole");
  }
  Vec3 GoalPos(const mjModel* /*m*/, const mjData* d) const override { return SitePos(d, hole_); }
  bool Success(const mjModel* m, const mjData* d) const override {
    return std::abs(GoalPos(m, d)[1] - ObjectPos(m, d)[1]) <= 0.02;
  }
  // Line up in x and z 7 cm below the button face while backing off, then push along +y.
  Action Expert(const mjModel* m, const mjData* d) const override {
    const Vec3 hand = HandPos(d);
    const Vec3 aim = ObjectPos(m, d) + Vec3{0, 0, -0.07};
    const bool aligned = std::abs(hand[0] - aim[0]) <= 0.02 && std::abs(hand[2] - aim[2]) <= 0.02;
    const Vec3 to = aligned ? aim + Vec3{0, 0.02, 0} : Vec3{aim[0], hand[1] - 0.1, aim[2]};
    return MoveToward(hand, to, 25, 0.0);
  }

 private:
  int hole_ = -1;
};

class CoffeeButton : public Task {
 public:
  CoffeeButton()
      : Task({"coffee-button",
              "Push a button on the coffee machine.",
              "coffee_machine",
              "goal_slidey",
              "buttonStart",
              {0, 0.4, 0.2},
              {-0.1, 0.8, -0.001},
              {0.1, 0.9, 0.001},
              0.0}) {}

  // A blue machine with a red button on the front of its head, a drip tray and a free mug.
  std::string ObjectsXml() const override {
    std::ostringstream x;
    x << "<body name=\"coffee_machine\" pos=\"0 0.85 0\" childclass=\"obj\">\n"
      << Geom("box", {0, 0, 0.185}, {0.1, 0.098, 0.185}, colour::kBlue)
      << Geom("box", {0, -0.133, 0.3}, {0.1, 0.035, 0.07}, colour::kBlue)
      << Geom("cylinder", {0, -0.15, 0.215}, {0.012, 0.015}, colour::kDark)
      << Geom("box", {0, -0.2, 0.005}, {0.07, 0.06, 0.005}, colour::kDark)
      << Site("coffee_goal", {0, -0.19, 0.3})
      << "<body name=\"cmbutton\" pos=\"0 -0.19 0.3\">\n"
         "<inertial pos=\"0 0 0\" mass=\"0.1\" diaginertia=\"1e-4 1e-4 1e-4\"/>\n"
         "<joint name=\"goal_slidey\" type=\"slide\" axis=\"0 1 0\" range=\"0 0.03\" "
         "damping=\"1\"/>\n"
      << Geom("cylinder", {0, 0, 0}, {0.032, 0.03}, colour::kRed, "zaxis=\"0 1 0\"")
      << Site("buttonStart", {0, -0.03, 0}) << "</body>\n"
      << "</body>\n"
      << "<body name=\"mug\" pos=\"0 0.63 0.04\">\n"
         "<freejoint name=\"mug_free\"/>\n"
         "<inertial pos=\"0 0 0\" mass=\"0.11\" diaginertia=\"5e-5 5e-5 5e-5\"/>\n"
      << Geom("cylinder", {0, 0, 0}, {0.028, 0.033}, colour::kWhite,
              "contype=\"1\" conaffinity=\"1\"")
      << Geom("box", {0.035, 0, 0.005}, {0.008, 0.004, 0.018}, colour::kWhite,
              "contype=\"1\" conaffinity=\"1\"")
      << "</body>\n";
    return x.str();
  }
  void Bind(const mjModel* m) override {
    Task::Bind(m);
    goal_ = Id(m, mjOBJ_SITE, "coffee_goal");
    mug_qpos_ = m->jnt_qposadr[Id(m, mjOBJ_JOINT, "mug_free")];
  }
  // The machine as the task says; the mug stands under the spout, on the drip tray.
  void Randomize(mjModel* m, mjData* d, std::mt19937_64& rng) const override {
    Task::Randomize(m, d, rng);
    const double* machine = m->body_pos + 3 * root_body_;
    const double mug[7] = {machine[0], machine[1] - 0.22, machine[2] + 0.0435, 1, 0, 0, 0};
    for (int i = 0; i < 7; ++i) d->qpos[mug_qpos_ + i] = mug[i];
  }
  Vec3 GoalPos(const mjModel* /*m*/, const mjData* d) const override { return SitePos(d, goal_); }
  bool Success(const mjModel* m, const mjData* d) const override {
    return std::abs(GoalPos(m, d)[1] - ObjectPos(m, d)[1]) <= 0.02;
  }
  // Line up 7 cm below the button in x and z, then drive 20 cm "through" it.
  Action Expert(const mjModel* m, const mjData* d) const override {
    const Vec3 hand = HandPos(d);
    const Vec3 aim = ObjectPos(m, d) + Vec3{0, 0, -0.07};
    const Vec3 off = hand - aim;
    const bool aligned = std::hypot(off[0], off[2]) <= 0.02;
    const Vec3 to = aligned ? aim + Vec3{0, 0.2, 0} : Vec3{aim[0], hand[1], aim[2]};
    return MoveToward(hand, to, 10, -1.0);
  }

 private:
  int goal_ = -1;
  int mug_qpos_ = -1;
};

}  // namespace

std::unique_ptr<Task> MakeButtonPressTopdown() { return std::make_unique<ButtonPressTopdown>(); }
std::unique_ptr<Task> MakeButtonPress() { return std::make_unique<ButtonPress>(); }
std::unique_ptr<Task> MakeCoffeeButton() { return std::make_unique<CoffeeButton>(); }

}  // namespace tevir::sim
