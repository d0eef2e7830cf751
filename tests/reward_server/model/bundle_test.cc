#include "reward_server/model/bundle.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "base/check.h"
#include "clients/synthetic_scene.h"
#include "tests/support/small_bundle.h"

namespace tevir {
namespace fs = std::filesystem;
namespace {

const std::vector<std::string> kViews = {"left", "top", "close"};

class BundleTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("tevir_bundle_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    MakeSmallBundle()->Save(dir_.string());
  }
  void TearDown() override { fs::remove_all(dir_); }

  nlohmann::json Manifest() const {
    std::ifstream in(dir_ / "manifest.json");
    return nlohmann::json::parse(in);
  }
  void WriteManifest(const nlohmann::json& m) const {
    std::ofstream(dir_ / "manifest.json") << m.dump();
  }
  // Loading must fail with a message containing `needle`.
  void ExpectRefused(const std::string& needle) const {
    try {
      ModelBundle::Load(dir_.string());
      FAIL() << "bundle accepted; expected an error with '" << needle << "'";
    } catch (const InvalidArgument& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  }

  fs::path dir_;
};

std::vector<RgbImage> Scene() {
  return SyntheticScene(4).Render(SyntheticScene(4).ExpertState(0.0));
}

// A saved bundle loads back: manifest fields, latents of the right shape, plans of H frames
// whose frame 0 is the first observation, decoded images, seeded plans repeat.
TEST_F(BundleTest, SaveLoadRoundTrip) {
  const auto bundle = ModelBundle::Load(dir_.string());
  EXPECT_EQ(bundle->horizon(), 8);
  EXPECT_EQ(bundle->views(), kViews);
  EXPECT_EQ(bundle->latent_dim(), 256);
  EXPECT_EQ(bundle->default_sampling().ddim_steps, 3);
  EXPECT_EQ(bundle->manifest()["version"], kBundleVersion);
  ASSERT_NE(bundle->mean_expert("drawer-open"), nullptr);
  EXPECT_FLOAT_EQ((*bundle->mean_expert("button-press"))[7][2][5], 0.5f);
  EXPECT_EQ(bundle->mean_expert("door-open"), nullptr);
  const auto images = Scene();
  std::vector<const RgbImage*> views;
  for (const RgbImage& im : images) views.push_back(&im);
  const MultiViewLatent first = bundle->EncodeViews(views);
  ASSERT_EQ(first.size(), 3u);
  EXPECT_EQ(first[0].size(), 256);
  const auto original = MakeSmallBundle();
  EXPECT_TRUE(first[1].isApprox(original->EncodeViews(views)[1]));
  SampleOptions o = bundle->default_sampling();
  o.seed = 5;
  const auto plan = bundle->GeneratePlan(first, "Open a drawer.", o);
  ASSERT_EQ(plan.size(), 8u);
  EXPECT_EQ(plan[0][2], first[2]);
  EXPECT_EQ(plan[7][1].size(), 256);
  EXPECT_EQ(plan[3][0], bundle->GeneratePlan(first, "Open a drawer.", o)[3][0]);
  EXPECT_EQ(plan[3][0], original->GeneratePlan(first, "Open a drawer.", o)[3][0]);
  const auto decoded = bundle->DecodeViews(plan[4]);
  ASSERT_EQ(decoded.size(), 3u);
  EXPECT_EQ(decoded[0].width, 64);
  EXPECT_THROW(bundle->GeneratePlan({first[0]}, "x", o), InvalidArgument);
}

// The batched paths give what the one-at-a-time ones give: plans of several episodes in one
// batch of the video model (seeded each by its own episode), the encoder over several
// observations, the decoder over several frames, the cached text embedding.
TEST_F(BundleTest, BatchesGiveWhatOneAtATimeGives) {
  const auto bundle = ModelBundle::Load(dir_.string());
  std::vector<std::vector<RgbImage>> scenes;
  for (uint64_t seed : {4, 5, 6}) {
    scenes.push_back(SyntheticScene(seed).Render(SyntheticScene(seed).ExpertState(0.2)));
  }
  std::vector<std::vector<const RgbImage*>> views(scenes.size());
  for (size_t i = 0; i < scenes.size(); ++i) {
    for (const RgbImage& im : scenes[i]) views[i].push_back(&im);
  }
  const BundleImageEncoder encoder(bundle);
  const std::vector<MultiViewLatent> together = encoder.EncodeBatch(views);
  ASSERT_EQ(together.size(), 3u);
  for (size_t i = 0; i < views.size(); ++i) {
    const MultiViewLatent alone = encoder.EncodeViews(views[i]);
    ASSERT_EQ(together[i].size(), 3u);
    for (size_t v = 0; v < 3; ++v) EXPECT_TRUE(together[i][v].isApprox(alone[v], 1e-5f)) << i;
  }

  const std::vector<std::string> texts = {"Open a drawer.", "Press the button.", "Open a drawer."};
  const std::vector<uint64_t> seeds = {7, 8, 9};
  SampleOptions o = bundle->default_sampling();
  std::vector<const MultiViewLatent*> firsts;
  for (const MultiViewLatent& z : together) firsts.push_back(&z);
  const auto plans = bundle->GeneratePlans(firsts, texts, seeds, o);
  ASSERT_EQ(plans.size(), 3u);
  int cells = 0, same = 0;
  for (size_t i = 0; i < plans.size(); ++i) {
    o.seed = seeds[i];
    const auto alone = bundle->GeneratePlan(together[i], texts[i], o);
    ASSERT_EQ(plans[i].size(), alone.size());
    EXPECT_EQ(plans[i][0][1], together[i][1]);
    for (size_t h = 1; h < alone.size(); ++h) {
      for (size_t v = 0; v < 3; ++v) {
        // Snapped to the codebook: equal unless rounding moved a cell across a boundary.
        for (int c = 0; c < alone[h][v].size();
             c += bundle->autoencoder().config().latent_channels) {
          ++cells;
          same += plans[i][h][v][c] == alone[h][v][c];
        }
      }
    }
  }
  EXPECT_GE(same, cells * 99 / 100) << same << " of " << cells << " cells equal";
  // Another episode's seed gives another plan: the batch does not share noise.
  EXPECT_NE(plans[0][5][0], plans[2][5][0]);
  EXPECT_THROW(bundle->GeneratePlans(firsts, {"x"}, seeds, o), InvalidArgument);
  EXPECT_THROW(bundle->video().SampleBatch({}, {}, {}, o), InvalidArgument);

  const auto frames = bundle->DecodeFrames({plans[0][1], plans[1][3]});
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[1][2].pixels, bundle->DecodeViews(plans[1][3])[2].pixels);
  EXPECT_EQ(bundle->EmbedText("Open a drawer."), bundle->text_encoder().Embed("Open a drawer."));
  EXPECT_EQ(bundle->EmbedText("Open a drawer."), bundle->EmbedText("Open a drawer."));

  // The plan source: latents first, images later, the same as made at once.
  const DiffusionPlanSource source(bundle, bundle->default_sampling());
  PlanRequest request{"drawer-open", "Open a drawer.", 9, &scenes[0], &together[0]};
  const PlanFrames whole = source.MakePlan(request);
  request.with_images = false;
  PlanFrames later = source.MakePlan(request);
  EXPECT_TRUE(later.images.empty());
  EXPECT_EQ(later.latents, whole.latents);
  source.AddImages(request, &later);
  ASSERT_EQ(later.images.size(), 8u);
  EXPECT_EQ(later.images[6][1].pixels, whole.images[6][1].pixels);
  EXPECT_EQ(later.images[0][0].pixels, scenes[0][0].pixels);
}

// The server adapters: the encoder gives the bundle's latents, the plan source seeds by
// episode and returns H latents and images.
TEST_F(BundleTest, ServerAdapters) {
  const auto bundle = ModelBundle::Load(dir_.string());
  const BundleImageEncoder encoder(bundle);
  EXPECT_EQ(encoder.input_width(), 64);
  EXPECT_EQ(encoder.latent_dim(), 256);
  const auto images = Scene();
  std::vector<const RgbImage*> views;
  for (const RgbImage& im : images) views.push_back(&im);
  const MultiViewLatent z = encoder.EncodeViews(views);
  EXPECT_TRUE(z[0].isApprox(encoder.Encode(images[0])));
  const DiffusionPlanSource plans(bundle, bundle->default_sampling());
  EXPECT_EQ(plans.horizon(), 8);
  const PlanRequest request{"drawer-open", "Open a drawer.", 9, &images, &z};
  const PlanFrames a = plans.MakePlan(request);
  ASSERT_EQ(a.latents.size(), 8u);
  ASSERT_EQ(a.images.size(), 8u);
  EXPECT_EQ(a.images[0][1].pixels, images[1].pixels);
  EXPECT_EQ(a.images[5].size(), 3u);
  EXPECT_EQ(a.latents[6][0], plans.MakePlan(request).latents[6][0]);
  const PlanRequest other{"drawer-open", "Open a drawer.", 10, &images, &z};
  EXPECT_NE(a.latents[6][0], plans.MakePlan(other).latents[6][0]);
  EXPECT_NE(a.model_id.find("tevir-8x8x4"), std::string::npos) << a.model_id;
  const PlanRequest no_latent{"drawer-open", "Open a drawer.", 9, &images, nullptr};
  EXPECT_THROW(plans.MakePlan(no_latent), InvalidArgument);
}

// kContinuous compares the autoencoder's output before quantisation, standardised like the
// codes: it is not the codebook latent, and the server's adapter says so in its id.
TEST_F(BundleTest, ContinuousEncoderSkipsTheCodebook) {
  const auto images = Scene();
  std::vector<const RgbImage*> views;
  for (const RgbImage& im : images) views.push_back(&im);
  const auto bundle = ModelBundle::Load(dir_.string());
  const MultiViewLatent z = bundle->EncodeViews(views, ModelBundle::Encoder::kContinuous);
  const MultiViewLatent codes = bundle->EncodeViews(views);
  ASSERT_EQ(z.size(), 3u);
  const auto raw = bundle->autoencoder().EncodeContinuous(views);
  const nlohmann::json m = Manifest();
  const auto mean = m["latent"]["mean"].get<std::vector<float>>();
  const auto sd = m["latent"]["std"].get<std::vector<float>>();
  ASSERT_EQ(z[0].size(), codes[0].size());
  for (int i = 0; i < z[0].size(); ++i) {
    ASSERT_NEAR(z[0][i], (raw[0][i] - mean[i % 4]) / sd[i % 4], 1e-5) << i;
  }
  EXPECT_GT((z[0] - codes[0]).norm(), 1e-4);
  EXPECT_EQ(bundle->EncoderFor(false, true), ModelBundle::Encoder::kContinuous);
  const BundleImageEncoder encoder(bundle, ModelBundle::Encoder::kContinuous);
  EXPECT_NE(encoder.id().find("+ze"), std::string::npos) << encoder.id();
  EXPECT_EQ(encoder.EncodeViews(views)[2], z[2]);
  EXPECT_EQ(encoder.EncodeBatch({views, views})[1][1], z[1]);

  // Snapped, the continuous latent is the codebook latent again; a plan source that snaps
  // its first frame gives the plan it gives from the codes.
  const MultiViewLatent back = bundle->SnapViews(z);
  for (size_t v = 0; v < back.size(); ++v) {
    EXPECT_TRUE(back[v].isApprox(codes[v], 1e-5f)) << v;
  }
  EXPECT_THROW(bundle->SnapViews({Eigen::VectorXf::Zero(3)}), InvalidArgument);
  const DiffusionPlanSource snapping(bundle, bundle->default_sampling(), true);
  const PlanFrames from_ze =
      snapping.MakePlan({"drawer-open", "Open a drawer.", 9, &images, &z, false});
  const PlanFrames from_codes =
      DiffusionPlanSource(bundle, bundle->default_sampling())
          .MakePlan({"drawer-open", "Open a drawer.", 9, &images, &codes, false});
  ASSERT_EQ(from_ze.latents.size(), 8u);
  for (size_t h = 0; h < 8; ++h) {
    EXPECT_TRUE(from_ze.latents[h][1].isApprox(from_codes.latents[h][1], 1e-4f)) << h;
  }
  EXPECT_FALSE(from_ze.latents[0][0].isApprox(z[0], 1e-3f));
}

// A bundle without a fast encoder refuses the fast path; with one (fast_encoder.pt and the
// manifest section), kFast encodes through it into the same space: codebook latents,
// standardised like the autoencoder's, and the server's adapter says so in its id.
TEST_F(BundleTest, FastEncoderIsOptional) {
  const auto images = Scene();
  std::vector<const RgbImage*> views;
  for (const RgbImage& im : images) views.push_back(&im);
  {
    const auto bundle = ModelBundle::Load(dir_.string());
    EXPECT_FALSE(bundle->has_fast_encoder());
    EXPECT_THROW(bundle->EncodeViews(views, ModelBundle::Encoder::kFast), InvalidArgument);
    EXPECT_THROW(BundleImageEncoder(bundle, ModelBundle::Encoder::kFast), InvalidArgument);
  }
  const auto plain = ModelBundle::Load(dir_.string());
  const FastEncoder fast(FastEncoderConfig::For(plain->autoencoder().config(), 8), 4);
  fast.Save((dir_ / "fast_encoder.pt").string());
  nlohmann::json m = Manifest();
  m["fast_encoder"] = {{"file", "fast_encoder.pt"}, {"channels", 8}, {"downsamples", 3}};
  WriteManifest(m);
  const auto bundle = ModelBundle::Load(dir_.string());
  ASSERT_TRUE(bundle->has_fast_encoder());
  const MultiViewLatent z = bundle->EncodeViews(views, ModelBundle::Encoder::kFast);
  ASSERT_EQ(z.size(), 3u);
  // The same as the fast encoder's codebook latents, standardised as the bundle does.
  const auto raw = fast.Encode(views, bundle->autoencoder());
  const auto mean = m["latent"]["mean"].get<std::vector<float>>();
  const auto sd = m["latent"]["std"].get<std::vector<float>>();
  for (int i = 0; i < z[1].size(); ++i) {
    ASSERT_NEAR(z[1][i], (raw[1][i] - mean[i % 4]) / sd[i % 4], 1e-5) << i;
  }
  const BundleImageEncoder encoder(bundle, ModelBundle::Encoder::kFast);
  EXPECT_NE(encoder.id().find("+fast"), std::string::npos) << encoder.id();
  EXPECT_EQ(encoder.EncodeViews(views)[2], z[2]);
  EXPECT_EQ(BundleImageEncoder(bundle).id().find("+fast"), std::string::npos);
  // The section must agree with the file.
  m["fast_encoder"]["channels"] = 16;
  WriteManifest(m);
  ExpectRefused("fast_encoder.channels");
  m["fast_encoder"]["channels"] = 8;
  m["fast_encoder"]["file"] = "missing.pt";
  WriteManifest(m);
  ExpectRefused("missing.pt");
}

TEST_F(BundleTest, RefusesMissingOrForeignManifest) {
  fs::remove(dir_ / "manifest.json");
  ExpectRefused("has no manifest.json");
  std::ofstream(dir_ / "manifest.json") << "{ not json";
  ExpectRefused("not JSON");
  std::ofstream(dir_ / "manifest.json") << R"({"format": "something-else"})";
  ExpectRefused("not a tevir bundle manifest");
  EXPECT_THROW(ModelBundle::Load((dir_ / "nowhere").string()), InvalidArgument);
}

TEST_F(BundleTest, RefusesOtherVersion) {
  nlohmann::json m = Manifest();
  m["version"] = 99;
  WriteManifest(m);
  ExpectRefused("format version 99");
}

TEST_F(BundleTest, RefusesMissingWeights) {
  fs::remove(dir_ / "video.pt");
  ExpectRefused("video file 'video.pt' is missing");
}

TEST_F(BundleTest, RefusesSizesThatDisagree) {
  nlohmann::json m = Manifest();
  m["video"]["base_channels"] = 16;
  WriteManifest(m);
  ExpectRefused("video.pt has base_channels = 8 but the manifest says video.base_channels = 16");
  m = Manifest();
  m["video"]["base_channels"] = 8;
  m["encoder"]["latent_channels"] = 5;
  WriteManifest(m);
  ExpectRefused("encoder.latent_channels = 5");
  m["encoder"]["latent_channels"] = 4;
  m["latent"]["mean"] = {0.0, 1.0};
  WriteManifest(m);
  ExpectRefused("latent.mean and latent.std need 4 values");
}

TEST_F(BundleTest, RefusesCorruptWeights) {
  fs::copy_file(dir_ / "text.pt", dir_ / "video.pt", fs::copy_options::overwrite_existing);
  ExpectRefused("not a tevir video model");
}

TEST_F(BundleTest, RefusesTruncatedBaselines) {
  fs::resize_file(dir_ / "mean_expert.f32", 100);
  ExpectRefused("mean_expert.f32 has 100 bytes");
}

TEST_F(BundleTest, RefusesFilesOutsideTheBundle) {
  nlohmann::json m = Manifest();
  m["text"]["file"] = "../text.pt";
  WriteManifest(m);
  ExpectRefused("must be a file name in the bundle");
}

}  // namespace
}  // namespace tevir
