#pragma once

#include <initializer_list>
#include <string>
#include <string_view>

#include "sim_bridge/tasks/task.h"

namespace tevir::sim {

/// Colours of the scenes (RGBA strings for MJCF): saturated for the task objects so they stay
/// visible in 64×64 images, neutral for the table.
namespace colour {
inline constexpr const char* kTable = "0.62 0.58 0.52 1";
inline constexpr const char* kRim = "0.45 0.45 0.47 1";
inline constexpr const char* kRed = "0.9 0.1 0.1 1";
inline constexpr const char* kYellow = "0.95 0.8 0.1 1";
inline constexpr const char* kBlue = "0.1 0.3 0.9 1";
inline constexpr const char* kGreen = "0.1 0.7 0.2 1";
inline constexpr const char* kOrange = "1 0.5 0 1";
inline constexpr const char* kMagenta = "0.85 0.1 0.75 1";
inline constexpr const char* kCyan = "0.1 0.8 0.9 1";
inline constexpr const char* kPurple = "0.5 0.15 0.8 1";
inline constexpr const char* kWhite = "0.92 0.92 0.92 1";
inline constexpr const char* kDark = "0.15 0.15 0.17 1";
}  // namespace colour

/// A number as MJCF text (up to 9 significant digits).
std::string Num(double v);
/// Numbers separated by spaces.
std::string Nums(std::initializer_list<double> v);
std::string Nums(const Vec3& v);

/// One <geom/> element: `type` box/cylinder/capsule/sphere, `pos` in the body frame, `size` as
/// MJCF wants it for the type, `rgba` a colour string, `extra` further attributes verbatim.
std::string Geom(std::string_view type, const Vec3& pos, std::initializer_list<double> size,
                 std::string_view rgba, std::string_view extra = "");
/// One <site/> element (group 5, hidden in renders by default).
std::string Site(std::string_view name, const Vec3& pos);

/// The complete MJCF of a scene: options, defaults (class "obj" for the task objects' geoms and
/// joints), table with rim, lights, cameras "left", "top", "close", the mocap body, the floating
/// hand with two fingers and their actuators, the weld, and `objects_xml` in the worldbody.
std::string BuildSceneXml(const std::string& model_name, const std::string& objects_xml);

}  // namespace tevir::sim
