#include "reward_server/model/fast_encoder.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <random>

#include <gtest/gtest.h>

#include "base/check.h"
#include "clients/synthetic_scene.h"

namespace tevir {
namespace fs = std::filesystem;
namespace {

VqConfig SmallTeacher() {
  VqConfig vq;
  vq.channels = 8;
  vq.latent_channels = 4;
  vq.codebook_size = 16;
  return vq;
}

// The frames of a few synthetic expert episodes: what the distillation trains on.
std::vector<RgbImage> Frames(int n) {
  std::vector<RgbImage> out;
  const SyntheticScene scene(7);
  for (int i = 0; i < n; ++i) {
    for (RgbImage& im : scene.Render(scene.ExpertState(static_cast<double>(i) / (n - 1)))) {
      out.push_back(std::move(im));
    }
  }
  return out;
}

std::vector<const RgbImage*> Pointers(const std::vector<RgbImage>& images) {
  std::vector<const RgbImage*> out;
  for (const RgbImage& im : images) out.push_back(&im);
  return out;
}

// The FLOP count is the sum over the layers, checked by hand for the default sizes: three
// 4×4 stride-2 convolutions (3→32 at 32², 32→32 at 16² and 8²), a 3×3 one at 8² and a 1×1
// to D = 8. It is 3.4 times cheaper than the autoencoder's encoder of the same width.
TEST(FastEncoderTest, FlopsByHand) {
  FastEncoderConfig c;
  const double by_hand = 2.0 * (32 * 32 * 32 * 3 * 16 + 16 * 16 * 32 * 32 * 16 +
                                8 * 8 * 32 * 32 * 16 + 8 * 8 * 32 * 32 * 9 + 8 * 8 * 8 * 32);
  EXPECT_DOUBLE_EQ(c.Flops(), by_hand);
  VqConfig teacher;
  teacher.channels = 32;
  teacher.latent_channels = 8;
  EXPECT_GT(teacher.EncoderFlops() / c.Flops(), 3.0);
  EXPECT_EQ(c.latent_dim(), teacher.latent_dim());
}

// Distillation pulls the student's z_e toward the teacher's: the loss falls, and the student's
// quantised latents are codebook latents of the teacher's shape.
TEST(FastEncoderTest, DistillationLearnsTheTeachersOutput) {
  const VqAutoencoder teacher(SmallTeacher(), 3);
  FastEncoder student(FastEncoderConfig::For(teacher.config(), 16), 5);
  const std::vector<RgbImage> images = Frames(12);
  const std::vector<const RgbImage*> all = Pointers(images);
  std::mt19937_64 rng(1);
  std::uniform_int_distribution<size_t> pick(0, images.size() - 1);
  double first = 0, last = 0;
  for (int step = 0; step < 150; ++step) {
    std::vector<const RgbImage*> batch;
    for (int b = 0; b < 8; ++b) batch.push_back(all[pick(rng)]);
    const double loss = student.DistillStep(batch, teacher);
    ASSERT_TRUE(std::isfinite(loss));
    if (step < 10) first += loss / 10;
    if (step >= 140) last += loss / 10;
  }
  EXPECT_LT(last, 0.5 * first) << "first " << first << ", last " << last;
  const auto z = student.Encode(all, teacher);
  ASSERT_EQ(z.size(), images.size());
  for (const Eigen::VectorXf& v : z) ASSERT_EQ(v.size(), teacher.config().latent_dim());
  // Quantised: snapping again changes nothing.
  const auto again = teacher.Snap(z);
  for (size_t i = 0; i < z.size(); ++i) EXPECT_EQ(again[i], z[i]);
}

// A student of other sizes than its teacher is refused with both named.
TEST(FastEncoderTest, RefusesATeacherOfOtherSizes) {
  VqConfig other = SmallTeacher();
  other.latent_channels = 6;
  const VqAutoencoder teacher(other, 3);
  FastEncoder student(FastEncoderConfig::For(SmallTeacher(), 8), 5);
  const std::vector<RgbImage> images = Frames(2);
  EXPECT_THROW(student.DistillStep(Pointers(images), teacher), InvalidArgument);
  FastEncoderConfig bad;
  bad.image_size = 60;  // not divisible by 2^3
  EXPECT_THROW(FastEncoder(bad, 1), InvalidArgument);
}

// Save and Load give the same encoder; a file that is not one is refused.
TEST(FastEncoderTest, SaveLoadRoundTrip) {
  const fs::path dir = fs::temp_directory_path() / ("tevir_fast_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const FastEncoder a(FastEncoderConfig::For(SmallTeacher(), 8), 9);
  a.Save((dir / "f.pt").string());
  const FastEncoder b = FastEncoder::Load((dir / "f.pt").string());
  EXPECT_EQ(b.config().channels, 8);
  EXPECT_EQ(b.parameter_count(), a.parameter_count());
  const std::vector<RgbImage> images = Frames(2);
  const auto za = a.EncodeContinuous(Pointers(images));
  const auto zb = b.EncodeContinuous(Pointers(images));
  for (size_t i = 0; i < za.size(); ++i) EXPECT_EQ(za[i], zb[i]);
  std::ofstream(dir / "junk.pt") << "not a checkpoint";
  EXPECT_THROW(FastEncoder::Load((dir / "junk.pt").string()), InvalidArgument);
  EXPECT_THROW(FastEncoder::Load((dir / "missing.pt").string()), InvalidArgument);
  // An autoencoder checkpoint is not a fast encoder.
  VqAutoencoder(SmallTeacher(), 1).Save((dir / "vq.pt").string());
  EXPECT_THROW(FastEncoder::Load((dir / "vq.pt").string()), InvalidArgument);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace tevir
