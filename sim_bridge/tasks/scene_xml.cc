#include "sim_bridge/tasks/scene_xml.h"

#include <cmath>
#include <cstdio>
#include <sstream>

namespace tevir::sim {
namespace {

Vec3 Cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

Vec3 Normalized(const Vec3& a) {
  const double n = Norm(a);
  return {a[0] / n, a[1] / n, a[2] / n};
}

// A fixed camera at `pos` looking at `target` with world +z as up: MJCF xyaxes (camera x =
// image right, camera y = image up).
std::string LookAtCamera(std::string_view name, const Vec3& pos, const Vec3& target, double fovy) {
  const Vec3 forward = Normalized(target - pos);
  const Vec3 right = Normalized(Cross(forward, {0, 0, 1}));
  const Vec3 up = Cross(right, forward);
  std::ostringstream out;
  out << "<camera name=\"" << name << "\" mode=\"fixed\" pos=\"" << Nums(pos) << "\" xyaxes=\""
      << Nums(right) << " " << Nums(up) << "\" fovy=\"" << Num(fovy) << "\"/>\n";
  return out.str();
}

// One finger: a claw plate and an inner friction pad on a slide along the hand's y (world y).
// `side` is -1 for the right claw (at hand y -0.05, closes towards +y), +1 for the left one.
std::string Finger(int side) {
  const bool right = side < 0;
  const std::string claw = right ? "rightclaw" : "leftclaw";
  const std::string joint = right ? "r_close" : "l_close";
  const std::string range = right ? "0 0.04" : "-0.04 0";
  const std::string site = right ? "rightEndEffector" : "leftEndEffector";
  const double inward = -0.003 * side;
  std::ostringstream out;
  out << "<body name=\"" << claw << "\" pos=\"0 " << Num(0.05 * side) << " 0\">\n"
      << "<inertial pos=\"0 0 0\" mass=\"0.05\" diaginertia=\"2e-5 2e-5 2e-5\"/>\n"
      << "<joint name=\"" << joint << "\" type=\"slide\" axis=\"0 1 0\" limited=\"true\" range=\""
      << range << "\" armature=\"100\" damping=\"1000\"/>\n"
      << Geom("box", {0, 0, 0}, {0.045, 0.003, 0.015}, colour::kWhite, "class=\"hand\"")
      << Geom("box", {0, inward, 0}, {0.045, 0.003, 0.015}, colour::kWhite, "class=\"pad\"")
      << "<site name=\"" << site << "\" pos=\"0.045 0 0\" size=\"0.005\" group=\"5\"/>\n"
      << "</body>\n";
  return out.str();
}

}  // namespace

std::string Num(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.9g", v == 0.0 ? 0.0 : v);
  return buffer;
}

std::string Nums(std::initializer_list<double> v) {
  std::string out;
  for (double x : v) {
    if (!out.empty()) out += ' ';
    out += Num(x);
  }
  return out;
}

std::string Nums(const Vec3& v) { return Nums({v[0], v[1], v[2]}); }

std::string Geom(std::string_view type, const Vec3& pos, std::initializer_list<double> size,
                 std::string_view rgba, std::string_view extra) {
  std::ostringstream out;
  out << "<geom type=\"" << type << "\" pos=\"" << Nums(pos) << "\" size=\"" << Nums(size)
      << "\" rgba=\"" << rgba << "\"";
  if (!extra.empty()) out << " " << extra;
  out << "/>\n";
  return out.str();
}

std::string Site(std::string_view name, const Vec3& pos) {
  std::ostringstream out;
  out << "<site name=\"" << name << "\" pos=\"" << Nums(pos) << "\" size=\"0.01\" group=\"5\"/>\n";
  return out.str();
}

std::string BuildSceneXml(const std::string& model_name, const std::string& objects_xml) {
  std::ostringstream x;
  x << "<mujoco model=\"" << model_name << "\">\n"
    << "<compiler angle=\"radian\" inertiafromgeom=\"auto\"/>\n"
    << "<option timestep=\"0.0025\" iterations=\"50\" tolerance=\"1e-10\" solver=\"Newton\" "
       "jacobian=\"dense\" cone=\"elliptic\"/>\n"
    << "<size njmax=\"1000\" nconmax=\"200\"/>\n"
    << "<visual>\n"
       "<global offwidth=\"256\" offheight=\"256\"/>\n"
       "<headlight ambient=\"0.4 0.4 0.4\" diffuse=\"0.4 0.4 0.4\" specular=\"0.1 0.1 0.1\"/>\n"
       "<map znear=\"0.01\"/>\n"
       "<quality shadowsize=\"4096\" offsamples=\"4\"/>\n"
       "</visual>\n"
    << "<asset>\n"
       "<texture name=\"sky\" type=\"skybox\" builtin=\"flat\" rgb1=\"0.5 0.495 0.48\" "
       "rgb2=\"0.5 0.495 0.48\" width=\"32\" height=\"32\"/>\n"
       "</asset>\n";
  // Defaults: "obj" for the task objects (touch only the hand), "hand" and "pad" for the
  // gripper, "deco" for purely visual geoms.
  x << "<default>\n"
       "<default class=\"obj\">\n"
       "<geom contype=\"0\" conaffinity=\"1\" condim=\"3\" solref=\"0.01 1\" "
       "solimp=\"0.99 0.99 0.01\"/>\n"
       "<joint armature=\"0.001\" damping=\"2\" limited=\"true\" solreflimit=\"0.005 1\" "
       "solimplimit=\"0.99 0.999 0.001\"/>\n"
       "</default>\n"
       "<default class=\"hand\">\n"
       "<geom contype=\"1\" conaffinity=\"1\" condim=\"3\" priority=\"1\" "
       "solref=\"0.005 1\" solimp=\"0.99 0.999 0.001\"/>\n"
       "</default>\n"
       "<default class=\"pad\">\n"
       "<geom contype=\"1\" conaffinity=\"1\" condim=\"4\" priority=\"1\" "
       "friction=\"2 0.1 0.002\" solref=\"0.01 1\" solimp=\"0.95 0.99 0.01\" "
       "margin=\"0.001\"/>\n"
       "</default>\n"
       "<default class=\"deco\">\n"
       "<geom contype=\"0\" conaffinity=\"0\" group=\"1\"/>\n"
       "</default>\n"
       "</default>\n";
  x << "<worldbody>\n"
    << "<light directional=\"true\" diffuse=\"0.3 0.3 0.3\" specular=\"0.3 0.3 0.3\" "
       "pos=\"-1 -1 1\" dir=\"1 1 -1\"/>\n"
       "<light directional=\"true\" diffuse=\"0.3 0.3 0.3\" specular=\"0.3 0.3 0.3\" "
       "pos=\"1 -1 1\" dir=\"-1 1 -1\"/>\n"
       "<light directional=\"true\" diffuse=\"0.3 0.3 0.3\" specular=\"0.3 0.3 0.3\" "
       "pos=\"0 1 1\" dir=\"0 -1 -1\"/>\n";
  // Cameras: top = straight down (+x right, far edge up), left = from the robot's left rear,
  // close = from the right, near the table.
  x << "<camera name=\"top\" mode=\"fixed\" pos=\"0 0.5 1.5\" xyaxes=\"1 0 0 0 1 0\" "
       "fovy=\"45\"/>\n"
    << LookAtCamera("left", {-0.5, 0.0, 0.4}, {0.0, 0.6, 0.0}, 45)
    << LookAtCamera("close", {0.75, 0.075, 0.7}, {-0.33, 0.74, 0.0}, 60);
  // Floor, table (top surface at z = 0, 1.4 x 0.8 m centred at (0, 0.6)), legs and rim.
  x << Geom("plane", {0, 0.6, -0.913}, {3, 3, 0.1}, "0.3 0.3 0.32 1",
            "contype=\"0\" conaffinity=\"1\"")
    << "<body name=\"tablelink\" pos=\"0 0.6 0\">\n"
    << Geom("box", {0, 0, -0.027}, {0.7, 0.4, 0.027}, colour::kTable,
            "name=\"table_top\" contype=\"0\" conaffinity=\"1\"");
  for (double lx : {-0.65, 0.65}) {
    for (double ly : {-0.35, 0.35}) {
      x << Geom("box", {lx, ly, -0.47}, {0.03, 0.03, 0.443}, colour::kRim, "class=\"deco\"");
    }
  }
  x << Geom("box", {0, -0.39, 0.06}, {0.7, 0.01, 0.06}, colour::kRim,
            "contype=\"0\" conaffinity=\"1\"")
    << Geom("box", {0, 0.39, 0.06}, {0.7, 0.01, 0.06}, colour::kRim,
            "contype=\"0\" conaffinity=\"1\"")
    << Geom("box", {-0.69, 0, 0.06}, {0.01, 0.38, 0.06}, colour::kRim,
            "contype=\"0\" conaffinity=\"1\"")
    << Geom("box", {0.69, 0, 0.06}, {0.01, 0.38, 0.06}, colour::kRim,
            "contype=\"0\" conaffinity=\"1\"")
    << "</body>\n";
  // The mocap target and the floating hand. Hand frame: local x points down (world -z), local
  // y = world y (the fingers' axis), local z = world x.
  x << "<body name=\"mocap\" mocap=\"true\" pos=\"0 0.6 0.2\" quat=\"0.70710678 0 0.70710678 0\">\n"
    << Geom("sphere", {0, 0, 0}, {0.005}, "0 0 0 0", "contype=\"0\" conaffinity=\"0\" group=\"5\"")
    << "</body>\n"
    << "<body name=\"hand\" pos=\"0 0.6 0.2\" quat=\"0.70710678 0 0.70710678 0\">\n"
    << "<freejoint name=\"hand_free\"/>\n"
    << "<inertial pos=\"0 0 0\" mass=\"1\" diaginertia=\"0.002 0.002 0.002\"/>\n"
    << Geom("box", {-0.05, 0, 0}, {0.02, 0.055, 0.025}, colour::kDark,
            "name=\"palm\" class=\"hand\"")
    << Geom("cylinder", {-0.12, 0, 0}, {0.025, 0.05}, colour::kDark,
            "name=\"wrist\" class=\"deco\" zaxis=\"1 0 0\"")
    << Finger(-1) << Finger(+1) << "</body>\n";
  x << objects_xml << "</worldbody>\n";
  x << "<equality>\n<weld name=\"mocap_weld\" body1=\"mocap\" body2=\"hand\" solref=\"0.02 1\"/>\n"
       "</equality>\n"
       "<actuator>\n"
       "<position name=\"r_close\" joint=\"r_close\" kp=\"400\" ctrllimited=\"true\" "
       "ctrlrange=\"-1 1\"/>\n"
       "<position name=\"l_close\" joint=\"l_close\" kp=\"400\" ctrllimited=\"true\" "
       "ctrlrange=\"-1 1\"/>\n"
       "</actuator>\n"
       "</mujoco>\n";
  return x.str();
}

}  // namespace tevir::sim
