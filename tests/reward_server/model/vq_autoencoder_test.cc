#include "reward_server/model/vq_autoencoder.h"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "base/check.h"
#include "clients/synthetic_scene.h"

namespace tevir {
namespace {

VqConfig Small() {
  VqConfig c;
  c.channels = 16;
  c.latent_channels = 4;
  c.codebook_size = 32;
  return c;
}

std::vector<RgbImage> Frames(int n) {
  std::vector<RgbImage> out;
  for (int i = 0; i < n; ++i) {
    const SyntheticScene scene(static_cast<uint64_t>(i));
    for (RgbImage& im : scene.Render(scene.ExpertState(i / std::max(1.0, n - 1.0)))) {
      out.push_back(std::move(im));
    }
  }
  return out;
}

std::vector<const RgbImage*> Ptrs(const std::vector<RgbImage>& v) {
  std::vector<const RgbImage*> out;
  for (const RgbImage& im : v) out.push_back(&im);
  return out;
}

// Latents have grid² · D values made of codebook entries, decoded images the input size, and
// encoding is deterministic.
TEST(VqAutoencoderTest, Shapes) {
  const VqAutoencoder model(Small(), 1);
  EXPECT_EQ(model.config().grid(), 8);
  EXPECT_EQ(model.config().latent_dim(), 8 * 8 * 4);
  EXPECT_GT(model.parameter_count(), 1000);
  const std::vector<RgbImage> images = Frames(2);
  const auto z = model.Encode(Ptrs(images));
  ASSERT_EQ(z.size(), images.size());
  EXPECT_EQ(z[0].size(), 256);
  EXPECT_TRUE(z[0].isApprox(model.Encode({&images[0]})[0]));
  const auto back = model.Decode(z);
  ASSERT_EQ(back.size(), images.size());
  EXPECT_EQ(back[0].width, 64);
  EXPECT_EQ(back[0].pixels.size(), 64u * 64u * 3u);
  EXPECT_THROW(model.Encode({}), InvalidArgument);
  const RgbImage small(32, 32);
  EXPECT_THROW(model.Encode({&small}), InvalidArgument);
  EXPECT_THROW(model.Decode({Eigen::VectorXf::Zero(3)}), InvalidArgument);
}

// Snap picks the codes that Encode's quantisation picks, bit for bit: it computes the same
// distances outside torch's argmin (vq_autoencoder.cc).
TEST(VqAutoencoderTest, SnapPicksTheCodesEncodePicks) {
  const VqAutoencoder model(Small(), 7);
  const std::vector<RgbImage> images = Frames(12);
  const auto continuous = model.EncodeContinuous(Ptrs(images));
  const auto snapped = model.Snap(continuous);
  const auto encoded = model.Encode(Ptrs(images));
  ASSERT_EQ(snapped.size(), encoded.size());
  for (size_t i = 0; i < encoded.size(); ++i) {
    EXPECT_EQ(snapped[i], encoded[i]) << "image " << i;
    EXPECT_NE(snapped[i], continuous[i]) << "image " << i;
  }
  // Snapped latents are codebook vectors already.
  const auto again = model.Snap(snapped);
  for (size_t i = 0; i < snapped.size(); ++i) EXPECT_EQ(again[i], snapped[i]);
  EXPECT_THROW(model.Snap({}), InvalidArgument);
  EXPECT_THROW(model.Snap({Eigen::VectorXf::Zero(3)}), InvalidArgument);
}

// A hundred steps on a small batch lower the reconstruction loss clearly. (With lr 1e-2 the
// loss plateaued at 0.82 of its start on an AVX2-only VM, and fell below 0.6 on an AVX-512 one:
// the step was at the edge of stable. 3e-3 gave 0.35 on the AVX2 VM.)
TEST(VqAutoencoderTest, TrainingLowersLoss) {
  VqConfig c = Small();
  c.learning_rate = 3e-3;
  c.channels = 32;
  VqAutoencoder model(c, 2);
  const std::vector<RgbImage> images = Frames(3);
  const auto batch = Ptrs(images);
  const double first = model.TrainStep(batch).reconstruction;
  double last = first;
  for (int i = 0; i < 100; ++i) last = model.TrainStep(batch).reconstruction;
  EXPECT_LT(last, 0.6 * first) << "first " << first << " last " << last;
}

// The state-metric term pulls the cosine of two images' standardised latents toward the target
// it is given, and refuses pairs outside the batch or a weight without pairs.
TEST(VqAutoencoderTest, PairTermPullsCosinesTowardTheirTargets) {
  VqConfig c = Small();
  c.learning_rate = 3e-3;
  VqAutoencoder model(c, 4);
  const std::vector<RgbImage> images = Frames(2);  // 2 scenes × 3 views
  const auto batch = Ptrs(images);
  const std::vector<LatentPair> pairs = {{0, 3, -0.5}, {1, 4, -0.5}, {2, 5, -0.5}};
  const double first = model.TrainStep(batch, {}, 0.0, pairs, 10.0).pair;
  double last = first;
  for (int i = 0; i < 60; ++i) last = model.TrainStep(batch, {}, 0.0, pairs, 10.0).pair;
  EXPECT_GT(first, 0.0);
  EXPECT_LT(last, 0.5 * first) << "first " << first << " last " << last;
  EXPECT_EQ(model.TrainStep(batch).pair, 0.0);  // off unless weighted
  EXPECT_THROW(model.TrainStep(batch, {}, 0.0, {{0, 6, 1.0}}, 1.0), InvalidArgument);
  EXPECT_THROW(model.TrainStep(batch, {}, 0.0, {}, 1.0), InvalidArgument);
  EXPECT_THROW(model.TrainStep(batch, {}, 0.0, pairs, -1.0), InvalidArgument);
}

// The same seed gives the same model; a saved model loads back with identical encodings; bad
// checkpoints are refused with a message.
TEST(VqAutoencoderTest, SeedAndSaveLoad) {
  const std::vector<RgbImage> images = Frames(1);
  const VqAutoencoder a(Small(), 7);
  const VqAutoencoder b(Small(), 7);
  EXPECT_TRUE(a.Encode({&images[0]})[0].isApprox(b.Encode({&images[0]})[0]));
  const auto dir = std::filesystem::temp_directory_path();
  const std::string path = (dir / ("tevir_vq_" + std::to_string(::getpid()) + ".pt")).string();
  a.Save(path);
  const VqAutoencoder loaded = VqAutoencoder::Load(path);
  EXPECT_EQ(loaded.config().latent_channels, 4);
  EXPECT_EQ(loaded.Encode({&images[1]})[0], a.Encode({&images[1]})[0]);
  std::ofstream(path, std::ios::trunc) << "not a checkpoint";
  try {
    VqAutoencoder::Load(path);
    FAIL() << "garbage accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("not a tevir autoencoder checkpoint"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(VqAutoencoder::Load(path + ".missing"), InvalidArgument);
  std::filesystem::remove(path);
  VqConfig bad = Small();
  bad.image_size = 60;
  EXPECT_THROW(VqAutoencoder(bad, 0), InvalidArgument);
}

// The learned encoder plugs into the ImageEncoder interface.
TEST(VqAutoencoderTest, ImageEncoderAdapter) {
  auto model = std::make_shared<const VqAutoencoder>(Small(), 3);
  const VqImageEncoder encoder(model);
  EXPECT_EQ(encoder.id(), "vq-8x8x4-k32");
  EXPECT_EQ(encoder.latent_dim(), 256);
  const std::vector<RgbImage> images = Frames(1);
  const MultiViewLatent z = encoder.EncodeViews(Ptrs(images));
  ASSERT_EQ(z.size(), 3u);
  EXPECT_TRUE(z[2].isApprox(encoder.Encode(images[2])));
}

}  // namespace
}  // namespace tevir
