#include "reward_server/model/demo_plan_source.h"

#include <filesystem>

#include <gtest/gtest.h>

#include "base/check.h"
#include "clients/synthetic_scene.h"
#include "reward_server/core/key_frames.h"
#include "reward_server/core/similarity.h"

namespace tevir {
namespace {

namespace fs = std::filesystem;

class DemoPlanSourceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("tevir_demo_plan_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
            "_" + std::to_string(reinterpret_cast<uintptr_t>(this)));
    SaveDemonstration(dir_.string(), SyntheticScene(0).ExpertDemo(20));
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

// The plan holds the demo's key frames, encoded, with frame 0 replaced by the episode's own
// first observation.
TEST_F(DemoPlanSourceTest, KeyFramesAndFirstObservation) {
  const PixelEncoder enc(64, 64, 16);
  const DemoPlanSource source({{"", dir_.string()}}, SyntheticScene::views(), 8, enc);
  EXPECT_EQ(source.horizon(), 8);

  const SyntheticScene other(5);
  const std::vector<RgbImage> first = other.Render(other.ExpertState(0));
  MultiViewLatent first_z;
  for (const RgbImage& im : first) first_z.push_back(enc.Encode(im));
  PlanRequest req{"drawer-open", "Open a drawer.", 0, &first, &first_z};
  const PlanFrames plan = source.MakePlan(req);

  ASSERT_EQ(plan.latents.size(), 8u);
  ASSERT_EQ(plan.images.size(), 8u);
  EXPECT_EQ(plan.model_id, "demo:pixels-16x16");
  EXPECT_EQ(plan.images[0][1].pixels, first[1].pixels);
  EXPECT_NEAR(Cosine(plan.latents[0][2], first_z[2]), 1.0, 1e-6);
  // Frame h is demo frame KeyFrameIndices(19, 8)[h].
  const Demonstration demo = LoadDemonstration(dir_.string(), SyntheticScene::views());
  const std::vector<int> k = KeyFrameIndices(19, 8);
  for (int h = 1; h < 8; ++h) {
    EXPECT_EQ(plan.images[h][0].pixels, demo.frames[k[h]][0].pixels) << "frame " << h;
    EXPECT_NEAR(Cosine(plan.latents[h][0], enc.Encode(demo.frames[k[h]][0])), 1.0, 1e-6);
  }
}

// A task without its own demonstration and no default is refused with a message.
TEST_F(DemoPlanSourceTest, UnknownTaskWithoutDefault) {
  const PixelEncoder enc(64, 64, 16);
  const DemoPlanSource source({{"drawer-open", dir_.string()}}, SyntheticScene::views(), 4, enc);
  PlanRequest req{"door-open", "Open a door.", 0, nullptr, nullptr};
  EXPECT_THROW(source.MakePlan(req), InvalidArgument);
  req.task_name = "drawer-open";
  EXPECT_EQ(source.MakePlan(req).latents.size(), 4u);
}

// Demonstrations that do not fit the encoder or the views fail at construction.
TEST_F(DemoPlanSourceTest, RejectsMismatchedDemos) {
  const PixelEncoder small(32, 32, 8);
  EXPECT_THROW(DemoPlanSource({{"", dir_.string()}}, SyntheticScene::views(), 8, small),
               InvalidArgument);
  const PixelEncoder enc(64, 64, 16);
  EXPECT_THROW(DemoPlanSource({{"", dir_.string()}}, {"left", "wrist"}, 8, enc), InvalidArgument);
  EXPECT_THROW(DemoPlanSource({{"", "/nonexistent/demo"}}, SyntheticScene::views(), 8, enc),
               InvalidArgument);
}

}  // namespace
}  // namespace tevir
