#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "reward_server/model/demonstration.h"
#include "reward_server/model/rgb_image.h"

namespace tevir {

/// A drawn stand-in for a simulated cell, for demos and tests before (and without) MuJoCo:
/// a table with a drawer and a gripper, seen from three cameras ("left", "top", "close").
/// The expert moves the gripper to the drawer handle, then pulls the drawer open. Each seed
/// shifts the cabinet, the gripper's start and the colours a little.
struct SceneState {
  double gripper_x = 0.0;  ///< table coordinates, [0, 1]
  double gripper_y = 0.0;
  double gripper_z = 0.0;    ///< height above the table, [0, 1]
  double drawer_open = 0.0;  ///< 0 closed .. 1 fully open
};

class SyntheticScene {
 public:
  /// `size` is the side of the square images, pixels.
  explicit SyntheticScene(uint64_t seed, int size = 64);

  /// The expert's state at progress p in [0, 1] (reach the handle, then pull).
  SceneState ExpertState(double p) const;
  /// A state of a policy that wanders randomly (reproducible from `step` and the seed).
  SceneState RandomState(int step) const;
  /// The three views of `state`, in the order of views().
  std::vector<RgbImage> Render(const SceneState& state) const;

  static std::vector<std::string> views() { return {"left", "top", "close"}; }

  /// An expert demonstration of `steps` frames (steps >= 2); success at the last frame.
  Demonstration ExpertDemo(int steps) const;

 private:
  uint64_t seed_;
  int size_;
  double cabinet_x_;
  double cabinet_y_;
  double start_x_;
  double start_y_;
  double tint_;
};

}  // namespace tevir
