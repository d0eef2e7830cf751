#include "reward_server/service/server_models.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <mutex>

#include <gtest/gtest.h>

#include "base/check.h"
#include "clients/observation.h"
#include "clients/synthetic_scene.h"
#include "reward_server/service/reward_service.h"
#include "reward_server/service/rnd_bank.h"
#include "tests/support/small_bundle.h"

namespace tevir {
namespace fs = std::filesystem;
namespace {

class ServerModelsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("tevir_server_models_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    MakeSmallBundle()->Save((dir_ / "bundle").string());
    config_.encoder = "vq";
    config_.plan_source = "diffusion";
    config_.bundle = (dir_ / "bundle").string();
  }
  void TearDown() override { fs::remove_all(dir_); }

  void ExpectRefused(const ServerConfig& c, const std::string& needle) {
    try {
      MakeServerModels(c);
      FAIL() << "accepted; expected '" << needle << "'";
    } catch (const InvalidArgument& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  }

  fs::path dir_;
  ServerConfig config_;
};

msg::Observation Obs(uint32_t step) {
  const SyntheticScene scene(2);
  return MakeObservation("env", 1, step, SyntheticScene::views(),
                         scene.Render(scene.ExpertState(step / 9.0)));
}

// The service with the bundle's encoder and diffusion plans answers every observation, and
// publishes a plan of H decoded frames per view; the task's seed makes the plan repeatable.
TEST_F(ServerModelsTest, ServesAnEpisodeWithGeneratedPlans) {
  ServerModels models = MakeServerModels(config_);
  EXPECT_EQ(models.plans->horizon(), 8);
  EXPECT_NE(models.encoder->id().find("tevir-8x8x4"), std::string::npos);
  std::mutex mutex;
  std::vector<msg::Reward> rewards;
  std::vector<msg::Plan> plans;
  RewardService service(config_, *models.encoder, *models.plans,
                        RewardService::Sinks{[&](const msg::Reward& r) {
                                               std::lock_guard<std::mutex> lock(mutex);
                                               rewards.push_back(r);
                                             },
                                             [&](const msg::Plan& p) {
                                               std::lock_guard<std::mutex> lock(mutex);
                                               plans.push_back(p);
                                             },
                                             [](const EpisodeKey&) {},
                                             {}},
                        [] { return int64_t{1'000'000'000}; });
  msg::Task task;
  task.source = "env";
  task.episode = 1;
  task.task_name = "drawer-open";
  task.text = "Open a drawer.";
  task.overrides.seed = 42;
  service.OnTask(task);
  for (uint32_t t = 0; t < 10; ++t) service.OnObservation(Obs(t));
  service.Drain();
  ASSERT_EQ(rewards.size(), 10u);
  for (uint32_t t = 0; t < 10; ++t) {
    EXPECT_EQ(rewards[t].status, msg::Status::kOk) << rewards[t].message;
    EXPECT_EQ(rewards[t].step, t);
    EXPECT_TRUE(std::isfinite(rewards[t].total));
  }
  ASSERT_EQ(plans.size(), 1u);
  EXPECT_EQ(plans[0].horizon, 8u);
  EXPECT_EQ(plans[0].frames.size(), 8u * 3u);
  EXPECT_NE(plans[0].model_id.find("tevir-"), std::string::npos) << plans[0].model_id;

  // The same seed and first observation give the same plan latents.
  const auto images = SyntheticScene(2).Render(SyntheticScene(2).ExpertState(0.0));
  std::vector<const RgbImage*> views;
  for (const RgbImage& im : images) views.push_back(&im);
  const MultiViewLatent z = models.encoder->EncodeViews(views);
  const PlanRequest request{"drawer-open", "Open a drawer.", 42, &images, &z};
  EXPECT_EQ(models.plans->MakePlan(request).latents[4][1],
            models.plans->MakePlan(request).latents[4][1]);
}

// Configs that do not fit the bundle are refused with the reason.
TEST_F(ServerModelsTest, RefusesConfigsThatDoNotFit) {
  ServerConfig c = config_;
  c.views = {"left", "close", "top"};
  ExpectRefused(c, "other views");
  c = config_;
  c.horizon = 6;
  ExpectRefused(c, "H = 8, the config says 6");
  c = config_;
  c.image_width = c.image_height = 32;
  ExpectRefused(c, "takes 64x64 images");
  c = config_;
  c.bundle = (dir_ / "nowhere").string();
  ExpectRefused(c, "is not a folder");
  c = config_;
  c.bundle.clear();
  ExpectRefused(c, "needs a model bundle");
  c = config_;
  c.encoder = "pixels";
  ExpectRefused(c, "needs encoder 'vq'");
}

// encoder.fast serves through the bundle's fast encoder (its id says so); it needs a bundle
// that has one, and the vq encoder kind.
TEST_F(ServerModelsTest, FastEncoderIsServedWhenTheBundleHasOne) {
  ServerConfig c = config_;
  c.fast_encoder = true;
  ExpectRefused(c, "has no fast encoder");
  const auto bundle = ModelBundle::Load(config_.bundle);
  FastEncoder(FastEncoderConfig::For(bundle->autoencoder().config(), 8), 2)
      .Save((dir_ / "bundle" / "fast_encoder.pt").string());
  nlohmann::json m = bundle->manifest();
  m["fast_encoder"] = {{"file", "fast_encoder.pt"}, {"channels", 8}, {"downsamples", 3}};
  std::ofstream(dir_ / "bundle" / "manifest.json") << m.dump();
  ServerModels models = MakeServerModels(c);
  EXPECT_NE(models.encoder->id().find("+fast"), std::string::npos) << models.encoder->id();
  EXPECT_EQ(MakeServerModels(config_).encoder->id().find("+fast"), std::string::npos);
  c.encoder = "pixels";
  c.plan_source = "demo";
  try {
    c.Validate();
    FAIL() << "encoder.fast accepted with the pixel encoder";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("encoder.fast needs encoder kind 'vq'"), std::string::npos)
        << e.what();
  }
}

// β > 0 adds the task's RND novelty to every reward; its state is saved to rnd_dir and a new
// server restores it (what a restart relies on).
TEST_F(ServerModelsTest, RndExplorationIsServedSavedAndRestored) {
  config_.rnd_dir = (dir_ / "rnd").string();
  ServerModels models = MakeServerModels(config_);
  ASSERT_NE(models.exploration, nullptr);
  std::mutex mutex;
  std::vector<msg::Reward> rewards;
  {
    RewardService service(
        config_, *models.encoder, *models.plans,
        RewardService::Sinks{[&](const msg::Reward& r) {
                               std::lock_guard<std::mutex> lock(mutex);
                               rewards.push_back(r);
                             },
                             {},
                             {},
                             {}},
        [] { return int64_t{1'000'000'000}; }, models.exploration.get());
    msg::Task task;
    task.source = "env";
    task.episode = 1;
    task.task_name = "drawer-open";
    task.text = "Open a drawer.";
    task.overrides.has_beta = true;
    task.overrides.beta = 0.5;
    service.OnTask(task);
    for (uint32_t t = 0; t < 6; ++t) service.OnObservation(Obs(t));
    service.Drain();
  }
  ASSERT_EQ(rewards.size(), 6u);
  EXPECT_EQ(rewards[0].status, msg::Status::kOk) << rewards[0].message;
  EXPECT_DOUBLE_EQ(rewards[0].expl, 0.5);  // β · 1: the first observation's novelty is 1
  for (const msg::Reward& r : rewards) {
    EXPECT_GE(r.expl, 0.0);
    EXPECT_DOUBLE_EQ(r.total, r.dist + r.prog + r.expl);
  }
  models.exploration->Save();
  EXPECT_TRUE(fs::exists(dir_ / "rnd" / "drawer-open.rnd"));

  // A new server (as after a restart) restores the task's RND from the folder.
  ServerModels again = MakeServerModels(config_);
  auto* bank = dynamic_cast<RndBank*>(again.exploration.get());
  ASSERT_NE(bank, nullptr);
  bank->ForTask("drawer-open", 3 * again.encoder->latent_dim());
  ASSERT_NE(bank->Find("drawer-open"), nullptr);
  EXPECT_EQ(bank->Find("drawer-open")->updates(), 6);

  // Without an exploration term, a config with β > 0 is refused at start.
  ServerConfig with_beta = config_;
  with_beta.defaults.params.beta = 0.1;
  EXPECT_THROW(RewardService(with_beta, *models.encoder, *models.plans, RewardService::Sinks{},
                             [] { return int64_t{0}; }),
               InvalidArgument);
}

}  // namespace
}  // namespace tevir
