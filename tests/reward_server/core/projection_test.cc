#include "reward_server/core/projection.h"

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

#include <unistd.h>

#include <gtest/gtest.h>

#include "base/check.h"
#include "reward_server/core/phase_projection.h"
#include "reward_server/core/similarity.h"

namespace tevir {
namespace {

namespace fs = std::filesystem;

fs::path TempFile(const std::string& name) {
  const fs::path dir =
      fs::temp_directory_path() / ("tevir-projection-test-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir / name;
}

LatentProjection Small() {
  LatentProjection p;
  p.views = {"left", "top"};
  p.maps = {(Eigen::MatrixXf(2, 3) << 1, 2, 3, 4, 5, 6).finished(),
            (Eigen::MatrixXf(2, 3) << -1, 0.5f, 0, 0, 0, 7).finished()};
  p.note = "a test";
  return p;
}

TEST(ProjectionTest, SavesAndLoadsTheSameMaps) {
  const fs::path file = TempFile("small.proj");
  SaveProjection(Small(), file.string());
  const auto back = LoadProjection(file.string());
  ASSERT_EQ(back->views, Small().views);
  EXPECT_EQ(back->note, "a test");
  EXPECT_EQ(back->source, file.string());
  for (size_t v = 0; v < 2; ++v) EXPECT_EQ(back->maps[v], Small().maps[v]);
  const MultiViewLatent z = {Eigen::Vector3f(1, 0, -1), Eigen::Vector3f(2, 2, 1)};
  const MultiViewLatent pz = back->Apply(z);
  EXPECT_FLOAT_EQ(pz[0][0], -2.0f);
  EXPECT_FLOAT_EQ(pz[1][1], 7.0f);
  EXPECT_THROW(back->Apply({Eigen::Vector3f(1, 0, 0)}), InvalidArgument);
  EXPECT_NO_THROW(back->CheckFits({"left", "top"}, {3, 3}));
  EXPECT_THROW(back->CheckFits({"top", "left"}, {3, 3}), InvalidArgument);
  EXPECT_THROW(back->CheckFits({"left", "top"}, {3, 4}), InvalidArgument);
}

TEST(ProjectionTest, RefusesBrokenFiles) {
  const fs::path file = TempFile("broken.proj");
  SaveProjection(Small(), file.string());
  std::string bytes;
  {
    std::ifstream in(file, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  const auto write = [&](const std::string& b) {
    std::ofstream(file, std::ios::binary | std::ios::trunc) << b;
  };
  write(bytes.substr(0, bytes.size() - 1));  // truncated
  EXPECT_THROW(LoadProjection(file.string()), InvalidArgument);
  write(bytes + "x");  // trailing bytes
  EXPECT_THROW(LoadProjection(file.string()), InvalidArgument);
  write("tevir-projection 2\n" + bytes.substr(bytes.find('\n') + 1));  // unknown version
  EXPECT_THROW(LoadProjection(file.string()), InvalidArgument);
  write("tevir-projection 1\nviews a\nshape 100000 100000\nnote\ndata\n");  // absurd size
  EXPECT_THROW(LoadProjection(file.string()), InvalidArgument);
  std::string nan = bytes;
  const float bad = std::nanf("");
  std::memcpy(nan.data() + nan.size() - 4, &bad, 4);
  write(nan);
  EXPECT_THROW(LoadProjection(file.string()), InvalidArgument);
  EXPECT_THROW(LoadProjection((file.parent_path() / "missing.proj").string()), InvalidArgument);
}

// Synthetic expert episodes: coordinate 0 moves with the task's phase (a hand, a drawer), the
// other five hold a large scene that differs by episode, plus noise. Raw cosines are carried
// by the scene; the fitted map must find coordinate 0 and make cosines follow the phase.
TEST(ProjectionTest, PhaseFitFindsWhatMovesWithTheTask) {
  std::mt19937 rng(7);
  std::normal_distribution<float> normal;
  std::vector<PhaseEpisode> episodes;
  for (int e = 0; e < 40; ++e) {
    PhaseEpisode ep;
    ep.task = e % 2;
    Eigen::VectorXf scene(6);
    for (int i = 0; i < 6; ++i) scene[i] = 5.0f + normal(rng);
    const int frames = 30 + e % 7;
    for (int t = 0; t < frames; ++t) {
      Eigen::VectorXf x = scene;
      for (int i = 0; i < 6; ++i) x[i] += 0.05f * normal(rng);
      x[0] = 0.5f * static_cast<float>(t) / static_cast<float>(frames - 1) + 0.02f * normal(rng);
      ep.latents.push_back({x});
    }
    episodes.push_back(std::move(ep));
  }
  PhaseFitOptions options;
  options.dims = 2;
  const LatentProjection p = FitPhaseProjection(episodes, {"a"}, options);
  ASSERT_EQ(p.rows(), 2);
  ASSERT_EQ(p.cols(), 6);
  const Eigen::VectorXf lead = p.maps[0].row(0).transpose();
  EXPECT_GT(std::abs(lead[0]), 0.9f * lead.norm());
  EXPECT_GT(p.maps[0].row(0).norm(), p.maps[0].row(1).norm());  // rows ordered by separation

  // On a held-out episode, centred as the reward centres: raw cosines cannot tell the first
  // frame from the last, projected ones set them apart.
  const PhaseEpisode& ep = episodes.back();
  const MultiViewLatent centre = MeanOfFrames(ep.latents);
  const auto compared = [&](const MultiViewLatent& z) { return p.Apply(Subtract(z, centre)); };
  const MultiViewLatent& first = ep.latents.front();
  const MultiViewLatent& last = ep.latents.back();
  EXPECT_GT(ViewSimilarity(first, last, {1.0}), 0.99);
  EXPECT_LT(ViewSimilarity(compared(first), compared(last), {1.0}), 0.0);
  EXPECT_GT(ViewSimilarity(compared(last), compared(ep.latents[ep.latents.size() - 2]), {1.0}),
            0.5);

  // Refused: episodes shorter than the phases, mismatched views, more dims than the latent.
  std::vector<PhaseEpisode> short_one = {PhaseEpisode{0, {first, first}}};
  EXPECT_THROW(FitPhaseProjection(short_one, {"a"}, options), InvalidArgument);
  EXPECT_THROW(FitPhaseProjection(episodes, {"a", "b"}, options), InvalidArgument);
  options.dims = 7;
  EXPECT_THROW(FitPhaseProjection(episodes, {"a"}, options), InvalidArgument);
  options.dims = 2;
  options.ridge = 0;
  EXPECT_THROW(FitPhaseProjection(episodes, {"a"}, options), InvalidArgument);
}

}  // namespace
}  // namespace tevir
