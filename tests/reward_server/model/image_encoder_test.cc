#include "reward_server/model/image_encoder.h"

#include <gtest/gtest.h>

#include "base/check.h"
#include "clients/synthetic_scene.h"
#include "reward_server/core/similarity.h"

namespace tevir {
namespace {

// The pixel encoder gives a standardised vector of side*side*3 values.
TEST(PixelEncoderTest, StandardisedOutput) {
  const PixelEncoder enc(64, 64, 16);
  EXPECT_EQ(enc.latent_dim(), 768);
  EXPECT_EQ(enc.id(), "pixels-16x16");
  const RgbImage image = SyntheticScene(1).Render(SyntheticScene(1).ExpertState(0.3))[0];
  const Eigen::VectorXf z = enc.Encode(image);
  ASSERT_EQ(z.size(), 768);
  EXPECT_NEAR(z.mean(), 0.0, 1e-4);
  EXPECT_NEAR(z.squaredNorm() / static_cast<float>(z.size()), 1.0, 1e-3);
}

// Brightness changes do not change the latent's direction; a different scene does.
TEST(PixelEncoderTest, InvariantToBrightnessNotToContent) {
  const PixelEncoder enc(64, 64, 16);
  const SyntheticScene scene(2);
  RgbImage a = scene.Render(scene.ExpertState(0.0))[1];
  RgbImage brighter = a;
  for (uint8_t& p : brighter.pixels) p = static_cast<uint8_t>(p / 2 + 40);
  const RgbImage later = scene.Render(scene.ExpertState(1.0))[1];
  EXPECT_GT(Cosine(enc.Encode(a), enc.Encode(brighter)), 0.99);
  EXPECT_LT(Cosine(enc.Encode(a), enc.Encode(later)), 0.95);
}

// A uniform image has no structure: the zero vector.
TEST(PixelEncoderTest, UniformImageIsZero) {
  const PixelEncoder enc(64, 64, 8);
  RgbImage grey(64, 64);
  std::fill(grey.pixels.begin(), grey.pixels.end(), 128);
  EXPECT_EQ(enc.Encode(grey).squaredNorm(), 0.0f);
}

// Wrong input sizes are refused with InvalidArgument.
TEST(PixelEncoderTest, RejectsWrongSize) {
  const PixelEncoder enc(64, 64, 16);
  EXPECT_THROW(enc.Encode(RgbImage(32, 64)), InvalidArgument);
  EXPECT_THROW(PixelEncoder(64, 64, 0), InvalidArgument);
  EXPECT_THROW(PixelEncoder(64, 64, 65), InvalidArgument);
}

}  // namespace
}  // namespace tevir
