#include "sim_bridge/renderer.h"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <memory>

#include <gtest/gtest.h>

#include "base/check.h"
#include "sim_bridge/mujoco_error.h"
#include "sim_bridge/sim_env.h"
#include "sim_bridge/tasks/task.h"

namespace tevir::sim {
namespace {

// A red box high up and a blue floor, seen by a camera from the front and one from above.
constexpr const char* kScene = R"(
<mujoco>
  <visual><global offwidth="64" offheight="64"/></visual>
  <worldbody>
    <light pos="0 -1 3" dir="0 0.3 -1"/>
    <geom type="plane" size="2 2 0.1" rgba="0.1 0.2 0.9 1"/>
    <geom type="box" pos="0 0 0.8" size="0.2 0.2 0.2" rgba="0.9 0.1 0.1 1"/>
    <camera name="front" pos="0 -3 0.5" xyaxes="1 0 0 0 0 1"/>
    <camera name="above" pos="0 0 4" xyaxes="1 0 0 0 1 0"/>
  </worldbody>
</mujoco>)";

struct Model {
  Model() {
    char error[512] = "";
    mjVFS vfs;
    mj_defaultVFS(&vfs);
    mj_makeEmptyFileVFS(&vfs, "scene.xml", static_cast<int>(std::strlen(kScene)));
    const int i = mj_findFileVFS(&vfs, "scene.xml");
    std::memcpy(vfs.filedata[i], kScene, std::strlen(kScene));
    m = mj_loadXML("scene.xml", &vfs, error, sizeof(error));
    mj_deleteVFS(&vfs);
    if (m != nullptr) {
      d = mj_makeData(m);
      mj_forward(m, d);
    }
  }
  ~Model() {
    if (d != nullptr) mj_deleteData(d);
    if (m != nullptr) mj_deleteModel(m);
  }
  mjModel* m = nullptr;
  mjData* d = nullptr;
};

// Average colour of a band of rows.
std::array<double, 3> Mean(const RgbImage& im, int row0, int row1) {
  std::array<double, 3> sum{0, 0, 0};
  for (int r = row0; r < row1; ++r) {
    for (int c = 0; c < im.width; ++c) {
      for (int k = 0; k < 3; ++k)
        sum[k] += im.pixels[(static_cast<size_t>(r) * im.width + c) * 3 + k];
    }
  }
  for (double& s : sum) s /= static_cast<double>((row1 - row0) * im.width);
  return sum;
}

// Images have the requested size, are not blank, differ between cameras, and are upright:
// seen from the front, the red box is in the upper half and the blue floor in the lower.
TEST(RendererTest, RendersUprightDistinctViews) {
  Model model;
  ASSERT_NE(model.m, nullptr);
  Renderer renderer(model.m, 64, 48, {"front", "above"});
  const std::vector<RgbImage> images = renderer.Render(model.m, model.d);
  ASSERT_EQ(images.size(), 2u);
  for (const RgbImage& im : images) {
    EXPECT_EQ(im.width, 64);
    EXPECT_EQ(im.height, 48);
    const auto [mn, mx] = std::minmax_element(im.pixels.begin(), im.pixels.end());
    EXPECT_GT(*mx - *mn, 50) << "blank image";
  }
  EXPECT_NE(images[0].pixels, images[1].pixels);
  const auto bottom = Mean(images[0], 36, 48);
  EXPECT_GT(bottom[2], bottom[0]) << "floor (blue) should be at the bottom";
  // Red pixels (the box) only in the upper half.
  int red_upper = 0;
  int red_lower = 0;
  for (int r = 0; r < 48; ++r) {
    for (int c = 0; c < 64; ++c) {
      const uint8_t* p = &images[0].pixels[(static_cast<size_t>(r) * 64 + c) * 3];
      if (p[0] > 150 && p[2] < 100) (r < 24 ? red_upper : red_lower) += 1;
    }
  }
  EXPECT_GT(red_upper, 10) << "red box not in the upper half: image upside down?";
  EXPECT_EQ(red_lower, 0);
  EXPECT_EQ(MujocoWarningCount(), 0) << LastMujocoWarning();
}

// Unknown cameras are refused with a message.
TEST(RendererTest, UnknownCamera) {
  Model model;
  EXPECT_THROW(Renderer(model.m, 64, 64, {"nope"}), InvalidArgument);
}

// Rendering twice gives identical pixels (deterministic).
TEST(RendererTest, Deterministic) {
  Model model;
  Renderer renderer(model.m, 32, 32, {"front"});
  EXPECT_EQ(renderer.Render(model.m, model.d)[0].pixels,
            renderer.Render(model.m, model.d)[0].pixels);
}

// Several renderers share the process's EGL display: destroying one leaves the others working
// (each frees its GL objects in its own context).
TEST(RendererTest, RenderersAreIndependent) {
  Model model;
  auto first = std::make_unique<Renderer>(model.m, 32, 32, std::vector<std::string>{"front"});
  Renderer second(model.m, 32, 32, {"front"});
  const std::vector<uint8_t> before = second.Render(model.m, model.d)[0].pixels;
  EXPECT_EQ(first->Render(model.m, model.d)[0].pixels, before);
  first.reset();
  EXPECT_EQ(second.Render(model.m, model.d)[0].pixels, before);
  Renderer third(model.m, 32, 32, {"front"});
  EXPECT_EQ(third.Render(model.m, model.d)[0].pixels, before);
}

// Every task's scene renders 64×64 views from "left", "top" and "close" that are not blank and
// differ from each other, with no MuJoCo warning.
TEST(RendererTest, RendersEveryTaskScene) {
  for (const std::string& task : TaskNames()) {
    SimEnv env(task);
    env.Reset(1);
    Renderer renderer(env.model(), 64, 64, {"left", "top", "close"});
    const std::vector<RgbImage> views = renderer.Render(env.model(), env.data());
    ASSERT_EQ(views.size(), 3u) << task;
    for (const RgbImage& v : views) {
      EXPECT_EQ(v.width, 64) << task;
      EXPECT_EQ(v.height, 64) << task;
      const auto [mn, mx] = std::minmax_element(v.pixels.begin(), v.pixels.end());
      EXPECT_GT(*mx - *mn, 80) << task << ": blank view";
    }
    EXPECT_NE(views[0].pixels, views[1].pixels) << task;
    EXPECT_NE(views[1].pixels, views[2].pixels) << task;
    EXPECT_NE(views[0].pixels, views[2].pixels) << task;
  }
  EXPECT_EQ(MujocoWarningCount(), 0) << LastMujocoWarning();
}

// The tasks of a shared scene show the same first frame for the same seed: only the
// instruction tells them apart.
TEST(RendererTest, SharedSceneTasksShowTheSameFirstFrame) {
  for (const char* scene : {"desk-a", "desk-b"}) {
    std::vector<std::vector<uint8_t>> first;
    for (const std::string& task : SceneTasks(scene)) {
      SCOPED_TRACE(task);
      SimEnv env(task);
      env.Reset(1000);
      Renderer renderer(env.model(), 64, 64, {"left", "top", "close"});
      const std::vector<RgbImage> views = renderer.Render(env.model(), env.data());
      ASSERT_EQ(views.size(), 3u);
      if (first.empty()) {
        for (const RgbImage& v : views) first.push_back(v.pixels);
        continue;
      }
      for (size_t i = 0; i < views.size(); ++i) EXPECT_EQ(views[i].pixels, first[i]) << i;
    }
  }
}

}  // namespace
}  // namespace tevir::sim
