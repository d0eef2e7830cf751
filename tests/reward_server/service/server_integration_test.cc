// End-to-end over loopback DDS: starts the real tevir-server process, plays demonstration
// frames to it as a client would, and checks every Reward.

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <thread>

#include <gtest/gtest.h>

#include "clients/observation.h"
#include "clients/synthetic_scene.h"
#include "idl/dds.h"
#include "reward_server/core/episode_reward.h"
#include "reward_server/model/demo_plan_source.h"
#include "reward_server/service/server_config.h"
#include "tests/support/child_process.h"
#include "tests/support/heartbeat.h"

namespace tevir {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using msg::Status;

constexpr uint32_t kDomain = 21;
constexpr int kSteps = 24;

msg::Observation Frame(const std::string& source, uint64_t episode, uint32_t step, uint64_t seed) {
  const SyntheticScene scene(seed);
  return MakeObservation(source, episode, step, SyntheticScene::views(),
                         scene.Render(scene.ExpertState(static_cast<double>(step) / (kSteps - 1))));
}

class ServerIntegrationTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("tevir_it_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    SaveDemonstration((dir_ / "demo").string(), SyntheticScene(0).ExpertDemo(kSteps));
    tag_ = "tevir-it-" + std::to_string(::getpid());
    std::ofstream(dir_ / "server.yaml")
        << "server_id: it-server\n"
        << "dds: {domain_id: " << kDomain << ", tag: " << tag_ << "}\n"
        << "plan_source: {kind: demo, horizon: 8, demos: "
           "{default: demo}}\n"
        << "limits: {task_wait_s: 1.0}\n"
        << "heartbeat_s: 0.2\n";
    server_ = std::make_unique<testing::ChildProcess>(
        std::vector<std::string>{TEVIR_SERVER_BIN, "serve", "--config",
                                 (dir_ / "server.yaml").string()},
        (dir_ / "server.log").string());
  }

  void TearDown() override {
    server_.reset();
    fs::remove_all(dir_);
  }

  std::string ServerLog() { return server_->Log(); }

  fs::path dir_;
  std::string tag_;
  std::unique_ptr<testing::ChildProcess> server_;
};

TEST_F(ServerIntegrationTest, ServesRewardsAndAnswersBadInput) {
  dds::DdsConfig dds_config = dds::TestConfig(kDomain);
  dds_config.tag = tag_;
  dds::Participant p(dds_config);
  dds::Writer<msg::Task> tasks(p, dds::kTaskTopic, dds::QosProfile::kTask);
  dds::Writer<msg::Observation> obs(p, dds::kObservationTopic, dds::QosProfile::kObservation);
  dds::Reader<msg::Reward> rewards(p, dds::kRewardTopic, dds::QosProfile::kReward);
  dds::Reader<msg::Plan> plans(p, dds::kPlanTopic, dds::QosProfile::kPlan);
  dds::Reader<msg::ServerStatus> status(p, dds::kServerStatusTopic, dds::QosProfile::kStatus);
  ASSERT_TRUE(obs.WaitForReaders(1, 20s)) << ServerLog();
  ASSERT_TRUE(rewards.WaitForWriters(1, 20s)) << ServerLog();
  // The server makes a plan's images only while a Plan reader is matched.
  ASSERT_TRUE(plans.WaitForWriters(1, 20s)) << ServerLog();
  // ... and the server's Reward writer has matched this Reward reader only once a heartbeat
  // reaches the Status reader made after it (tests/support/heartbeat.h).
  ASSERT_FALSE(testing::WaitForHeartbeat(status, 20s).empty()) << ServerLog();

  auto task = [&](uint64_t episode) {
    msg::Task t;
    t.source = "it";
    t.episode = episode;
    t.task_name = "drawer-open";
    t.text = "Open a drawer.";
    tasks.Write(t);
  };

  // Episode 1: a whole expert episode, written without waiting.
  task(1);
  for (uint32_t t = 0; t < kSteps; ++t) obs.Write(Frame("it", 1, t, 4));

  // Episode 2: each kind of malformed input, then good steps.
  task(2);
  msg::Observation o = Frame("it", 2, 0, 5);
  o.views[0].width = 32;
  obs.Write(o);  // BAD_IMAGE: size does not match bytes
  o = Frame("it", 2, 1, 5);
  o.views.pop_back();
  obs.Write(o);  // MISSING_VIEW
  o = Frame("it", 2, 2, 5);
  o.views[1].encoding = msg::Encoding::kPng;
  o.views[1].data = {1, 2, 3};
  obs.Write(o);  // BAD_IMAGE: not a PNG
  o = Frame("it", 2, 3, 5);
  o.has_sparse = true;
  o.sparse_reward = NAN;
  obs.Write(o);  // BAD_VALUE
  o = Frame("it", 2, 4, 5);
  o.views[2].data.resize(3 << 20);
  obs.Write(o);                     // TOO_LARGE
  obs.Write(Frame("it", 2, 5, 5));  // OK
  obs.Write(Frame("it", 2, 5, 5));  // STEP_OUT_OF_ORDER
  o = Frame("it", 2, 6, 5);
  for (auto& v : o.views) {
    RgbImage im(64, 64);
    im.pixels = v.data;
    v.encoding = msg::Encoding::kPng;
    v.data = EncodePng(im);
  }
  o.last = true;
  obs.Write(o);                     // OK, PNG views, last step
  obs.Write(Frame("it", 2, 7, 5));  // EPISODE_ENDED

  // Episode 3: never gets a Task.
  obs.Write(Frame("it", 3, 0, 6));

  // Collect: 24 + 9 + 1 rewards.
  std::map<uint64_t, std::vector<msg::Reward>> got;
  size_t total = 0;
  const auto deadline = std::chrono::steady_clock::now() + 30s;
  while (total < kSteps + 10 && std::chrono::steady_clock::now() < deadline) {
    std::vector<msg::Reward> batch;
    rewards.Take(&batch);
    for (auto& r : batch) got[r.episode].push_back(r);
    total += batch.size();
    if (batch.empty()) std::this_thread::sleep_for(2ms);
  }
  ASSERT_EQ(total, static_cast<size_t>(kSteps + 10)) << ServerLog();

  // Episode 1: count, order, and the same components as the offline computation.
  ASSERT_EQ(got[1].size(), static_cast<size_t>(kSteps));
  const ServerConfig defaults;
  const PixelEncoder enc(64, 64, 16);
  const DemoPlanSource source({{"", (dir_ / "demo").string()}}, defaults.views, 8, enc);
  auto encode = [&](const msg::Observation& ob, std::vector<RgbImage>* images) {
    MultiViewLatent z;
    for (const auto& v : ob.views) {
      RgbImage im(64, 64);
      im.pixels = v.data;
      z.push_back(enc.Encode(im));
      if (images != nullptr) images->push_back(im);
    }
    return z;
  };
  std::vector<RgbImage> first_images;
  const MultiViewLatent z0 = encode(Frame("it", 1, 0, 4), &first_images);
  const PlanFrames plan =
      source.MakePlan(PlanRequest{"drawer-open", "Open a drawer.", 0, &first_images, &z0});
  EpisodeReward offline(plan.latents, ViewSet{defaults.views, defaults.WeightsFor("drawer-open")},
                        defaults.ParamsFor("drawer-open"));
  for (uint32_t t = 0; t < kSteps; ++t) {
    const msg::Reward& r = got[1][t];
    const RewardComponents c = offline.Step(encode(Frame("it", 1, t, 4), nullptr));
    ASSERT_EQ(r.status, Status::kOk) << r.message;
    EXPECT_EQ(r.step, t);
    EXPECT_NEAR(r.total, c.total, 1e-12);
    EXPECT_NEAR(r.dist, c.dist, 1e-12);
    EXPECT_NEAR(r.prog, c.prog, 1e-12);
    EXPECT_EQ(r.h_star, static_cast<uint32_t>(c.h_star));
    EXPECT_EQ(r.m, static_cast<uint32_t>(c.m));
  }

  // Episode 2: one answer per observation, in order, with the right status.
  const std::vector<Status> expected = {
      Status::kBadImage,       Status::kMissingView, Status::kBadImage,
      Status::kBadValue,       Status::kTooLarge,    Status::kOk,
      Status::kStepOutOfOrder, Status::kOk,          Status::kEpisodeEnded};
  ASSERT_EQ(got[2].size(), expected.size());
  for (size_t i = 0; i < expected.size(); ++i) {
    EXPECT_EQ(got[2][i].status, expected[i])
        << "answer " << i << ": " << msg::StatusName(got[2][i].status) << " " << got[2][i].message;
    if (expected[i] != Status::kOk) {
      EXPECT_FALSE(got[2][i].message.empty());
    }
  }
  // Episode 3: unknown after task_wait_s.
  ASSERT_EQ(got[3].size(), 1u);
  EXPECT_EQ(got[3][0].status, Status::kUnknownEpisode);

  // Still serving after all that: a new episode gets rewards.
  task(4);
  obs.Write(Frame("it", 4, 0, 7));
  std::vector<msg::Reward> after;
  const auto deadline2 = std::chrono::steady_clock::now() + 10s;
  while (after.empty() && std::chrono::steady_clock::now() < deadline2) {
    rewards.Take(&after);
    std::this_thread::sleep_for(2ms);
  }
  ASSERT_EQ(after.size(), 1u);
  EXPECT_EQ(after[0].status, Status::kOk);

  // The plan of episode 1 and a heartbeat were published.
  std::vector<msg::Plan> plan_msgs;
  plans.Take(&plan_msgs);
  bool saw_plan = false;
  for (const auto& pm : plan_msgs) {
    if (pm.episode == 1) {
      saw_plan = true;
      EXPECT_EQ(pm.horizon, 8u);
      EXPECT_EQ(pm.frames.size(), 24u);
      EXPECT_EQ(pm.model_id, "demo:pixels-16x16");
    }
  }
  EXPECT_TRUE(saw_plan);
  const std::vector<msg::ServerStatus> beats = testing::WaitForHeartbeat(status, 5s);
  ASSERT_FALSE(beats.empty());
  EXPECT_EQ(beats.back().server_id, "it-server");
  EXPECT_GE(beats.back().rewards_ok, 1u);

  // SIGTERM stops it cleanly.
  const std::optional<int> wstatus = server_->Signal(SIGTERM, 10s);
  ASSERT_TRUE(wstatus.has_value()) << "server did not stop within 10 s of SIGTERM";
  EXPECT_TRUE(WIFEXITED(*wstatus));
  EXPECT_EQ(WEXITSTATUS(*wstatus), 0) << ServerLog();
  EXPECT_NE(ServerLog().find("stopped"), std::string::npos);
}

}  // namespace
}  // namespace tevir
