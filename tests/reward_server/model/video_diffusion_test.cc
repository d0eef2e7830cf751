#include "reward_server/model/video_diffusion.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <random>

#include <gtest/gtest.h>

#include "base/check.h"

namespace tevir {
namespace {

VideoUnetConfig Small() {
  VideoUnetConfig c;
  c.views = 2;
  c.latent_channels = 3;
  c.grid = 4;
  c.frames = 3;
  c.base_channels = 8;
  c.text_dim = 5;
  c.heads = 2;
  return c;
}

DiffusionConfig FastDiffusion() {
  DiffusionConfig d;
  d.train_timesteps = 50;
  d.learning_rate = 3e-3;
  d.ema_decay = 0.0;  // sampling weights follow training exactly
  return d;
}

std::vector<float> Random(size_t n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal;
  std::vector<float> v(n);
  for (float& x : v) x = normal(rng);
  return v;
}

VideoBatch Batch(const VideoUnetConfig& c, int b, uint32_t seed) {
  VideoBatch batch;
  batch.batch = b;
  batch.first = Random(static_cast<size_t>(b) * c.frame_size(), seed);
  batch.target = Random(static_cast<size_t>(b) * c.frames * c.frame_size(), seed + 1);
  batch.text = Random(static_cast<size_t>(b) * c.text_dim, seed + 2);
  return batch;
}

// Sampling returns frames × frame_size values, all finite; wrong sizes are refused.
TEST(VideoDiffusionTest, Shapes) {
  const VideoUnetConfig c = Small();
  EXPECT_EQ(c.frame_size(), 2 * 4 * 4 * 3);
  const VideoDiffusion model(c, FastDiffusion(), 1);
  EXPECT_GT(model.parameter_count(), 1000);
  SampleOptions o;
  o.ddim_steps = 3;
  const auto video = model.Sample(Random(c.frame_size(), 1), Random(c.text_dim, 2), o);
  ASSERT_EQ(video.size(), static_cast<size_t>(c.frames * c.frame_size()));
  for (float x : video) ASSERT_TRUE(std::isfinite(x));
  EXPECT_THROW(model.Sample(Random(3, 1), Random(c.text_dim, 2), o), InvalidArgument);
  EXPECT_THROW(model.Sample(Random(c.frame_size(), 1), Random(1, 2), o), InvalidArgument);
  o.ddim_steps = 0;
  EXPECT_THROW(model.Sample(Random(c.frame_size(), 1), Random(c.text_dim, 2), o), InvalidArgument);
  VideoBatch bad = Batch(c, 2, 3);
  bad.target.pop_back();
  VideoDiffusion trainable(c, FastDiffusion(), 1);
  EXPECT_THROW(trainable.TrainStep(bad, 0), InvalidArgument);
  VideoUnetConfig odd = c;
  odd.grid = 5;
  EXPECT_THROW(VideoDiffusion(odd, FastDiffusion(), 0), InvalidArgument);
}

// A seed makes sampling repeatable; another seed gives another video; guidance runs.
TEST(VideoDiffusionTest, SeededSampling) {
  const VideoUnetConfig c = Small();
  VideoDiffusion model(c, FastDiffusion(), 4);
  for (int i = 0; i < 3; ++i) model.TrainStep(Batch(c, 2, 10), static_cast<uint64_t>(i));
  const auto first = Random(c.frame_size(), 5);
  const auto text = Random(c.text_dim, 6);
  SampleOptions o;
  o.ddim_steps = 4;
  o.seed = 11;
  const auto a = model.Sample(first, text, o);
  EXPECT_EQ(a, model.Sample(first, text, o));
  o.seed = 12;
  EXPECT_NE(a, model.Sample(first, text, o));
  o.guidance = 2.0;
  const auto guided = model.Sample(first, text, o);
  EXPECT_EQ(guided.size(), a.size());
  EXPECT_NE(guided, model.Sample(first, text, SampleOptions{4, 1.0, 12}));
}

// Training on one fixed batch lowers its loss (same noise draws before and after).
TEST(VideoDiffusionTest, TrainingLowersLoss) {
  const VideoUnetConfig c = Small();
  VideoDiffusion model(c, FastDiffusion(), 2);
  const VideoBatch batch = Batch(c, 4, 20);
  double before = 0, after = 0;
  for (uint64_t s = 0; s < 8; ++s) before += model.Loss(batch, 100 + s);
  for (int i = 0; i < 60; ++i) model.TrainStep(batch, static_cast<uint64_t>(i));
  for (uint64_t s = 0; s < 8; ++s) after += model.Loss(batch, 100 + s);
  EXPECT_LT(after, 0.8 * before) << "before " << before / 8 << " after " << after / 8;
}

// A saved model loads back with the same samples; garbage and missing files are refused.
TEST(VideoDiffusionTest, SaveLoadRoundTrip) {
  const VideoUnetConfig c = Small();
  VideoDiffusion model(c, FastDiffusion(), 3);
  model.TrainStep(Batch(c, 2, 30), 0);
  const auto dir = std::filesystem::temp_directory_path();
  const std::string path = (dir / ("tevir_vd_" + std::to_string(::getpid()) + ".pt")).string();
  model.Save(path);
  model.SaveOptimizer(path + ".opt");
  VideoDiffusion loaded = VideoDiffusion::Load(path);
  loaded.LoadOptimizer(path + ".opt");
  EXPECT_EQ(loaded.unet_config().base_channels, 8);
  EXPECT_EQ(loaded.diffusion_config().train_timesteps, 50);
  SampleOptions o;
  o.ddim_steps = 3;
  const auto first = Random(c.frame_size(), 1);
  const auto text = Random(c.text_dim, 2);
  EXPECT_EQ(loaded.Sample(first, text, o), model.Sample(first, text, o));
  // Resumed training continues exactly like the original.
  const VideoBatch next = Batch(c, 2, 31);
  EXPECT_DOUBLE_EQ(loaded.TrainStep(next, 9), model.TrainStep(next, 9));
  // Without the training weights: the same samples, and a smaller file.
  model.Save(path + ".inference", /*training=*/false);
  EXPECT_LT(std::filesystem::file_size(path + ".inference"), std::filesystem::file_size(path));
  EXPECT_EQ(VideoDiffusion::Load(path + ".inference").Sample(first, text, o),
            model.Sample(first, text, o));
  std::filesystem::remove(path + ".inference");
  std::ofstream(path, std::ios::trunc) << "junk";
  try {
    VideoDiffusion::Load(path);
    FAIL() << "junk accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("not a tevir video model"), std::string::npos) << e.what();
  }
  EXPECT_THROW(VideoDiffusion::Load(path + ".missing"), InvalidArgument);
  std::filesystem::remove(path);
  std::filesystem::remove(path + ".opt");
}

}  // namespace
}  // namespace tevir
