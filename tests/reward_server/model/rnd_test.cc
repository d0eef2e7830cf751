#include "reward_server/model/rnd.h"

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include <gtest/gtest.h>

#include "base/check.h"

namespace tevir {
namespace {

MultiViewLatent Latent(uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal;
  MultiViewLatent z(2, Eigen::VectorXf(16));
  for (auto& v : z) {
    for (int i = 0; i < v.size(); ++i) v[i] = normal(rng);
  }
  return z;
}

RndConfig Small() {
  RndConfig c;
  c.input_dim = 32;
  c.hidden = 32;
  c.output_dim = 8;
  c.learning_rate = 1e-2;
  c.seed = 5;
  return c;
}

// Novelty is finite and >= 0; the first observation scores 1; a wrong size is refused.
TEST(RndTest, NoveltyIsFiniteAndNormalised) {
  RndExploration rnd(Small());
  EXPECT_DOUBLE_EQ(rnd.Novelty(Latent(1)), 1.0);
  for (uint32_t s = 2; s < 20; ++s) {
    const double n = rnd.Novelty(Latent(s));
    EXPECT_TRUE(std::isfinite(n));
    EXPECT_GE(n, 0.0);
  }
  EXPECT_EQ(rnd.updates(), 19);
  MultiViewLatent wrong(1, Eigen::VectorXf::Zero(5));
  EXPECT_THROW(rnd.Novelty(wrong), InvalidArgument);
  RndConfig bad = Small();
  bad.input_dim = 0;
  EXPECT_THROW(RndExploration{bad}, InvalidArgument);
}

// The predictor learns what it sees: a latent seen many times ends with a much smaller error
// than a latent never seen.
TEST(RndTest, FamiliarLatentsBecomeLessNovel) {
  RndExploration rnd(Small());
  const MultiViewLatent seen = Latent(7);
  const MultiViewLatent unseen = Latent(8);
  const double before = rnd.Error(seen);
  for (int i = 0; i < 200; ++i) rnd.Novelty(seen);
  EXPECT_LT(rnd.Error(seen), 0.1 * before);
  EXPECT_LT(rnd.Error(seen), 0.5 * rnd.Error(unseen));
}

// Save and Load keep both networks, the optimizer and the statistics: the restored RND goes on
// exactly like the original.
TEST(RndTest, SaveLoadContinuesExactly) {
  RndExploration rnd(Small());
  for (uint32_t s = 0; s < 10; ++s) rnd.Novelty(Latent(s));
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("tevir_rnd_" + std::to_string(::getpid()) + ".rnd"))
                               .string();
  rnd.Save(path);
  const auto restored = RndExploration::Load(path);
  EXPECT_EQ(restored->updates(), 10);
  EXPECT_EQ(restored->config().input_dim, 32);
  for (uint32_t s = 10; s < 15; ++s) {
    EXPECT_DOUBLE_EQ(restored->Novelty(Latent(s)), rnd.Novelty(Latent(s)));
  }
  std::ofstream(path, std::ios::trunc) << "junk";
  EXPECT_THROW(RndExploration::Load(path), InvalidArgument);
  EXPECT_THROW(RndExploration::Load(path + ".missing"), InvalidArgument);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace tevir
