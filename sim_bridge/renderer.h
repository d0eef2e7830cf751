#pragma once

#include <memory>
#include <string>
#include <vector>

#include "reward_server/model/rgb_image.h"
#include "sim_bridge/egl_context.h"

struct mjModel_;
struct mjData_;

namespace tevir::sim {

/// Renders named fixed cameras of a MuJoCo model into width x height RGB images, the right
/// way up (MuJoCo reads rows bottom to top; they are flipped). All cameras of one call are
/// drawn side by side into one offscreen buffer and read back with a single readPixels.
/// Owns its EGL context and MuJoCo render context; create, use and destroy it on one thread.
class Renderer {
 public:
  /// Throws InvalidArgument for a camera name the model lacks, EglError without EGL.
  Renderer(const mjModel_* model, int width, int height, std::vector<std::string> cameras);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  /// One image per camera, in the constructor's order. `data` is only read.
  std::vector<RgbImage> Render(const mjModel_* model, const mjData_* data);

  const std::vector<std::string>& cameras() const { return cameras_; }
  const EglContext& egl() const { return *egl_; }

 private:
  struct Impl;
  std::unique_ptr<EglContext> egl_;
  std::unique_ptr<Impl> impl_;
  int width_;
  int height_;
  std::vector<std::string> cameras_;
};

}  // namespace tevir::sim
