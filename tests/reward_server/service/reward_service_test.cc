#include "reward_server/service/reward_service.h"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>
#ifdef __linux__
#include <sys/resource.h>
#endif

#include "base/check.h"
#include "clients/observation.h"
#include "clients/synthetic_scene.h"
#include "reward_server/core/episode_reward.h"
#include "reward_server/model/demo_plan_source.h"
#include "reward_server/service/episode_store.h"

namespace tevir {
namespace {

namespace fs = std::filesystem;
using msg::Status;

// A service over a synthetic demonstration, with a fake clock and collecting sinks.
class RewardServiceTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    demo_dir_ = new fs::path(fs::temp_directory_path() /
                             ("tevir_service_demo_" + std::to_string(::getpid())));
    SaveDemonstration(demo_dir_->string(), SyntheticScene(0).ExpertDemo(24));
  }
  static void TearDownTestSuite() {
    fs::remove_all(*demo_dir_);
    delete demo_dir_;
  }

  void SetUp() override {
    config_.demos = {{"", demo_dir_->string()}};
    config_.workers = 2;
    config_.task_wait_s = 2.0;
    config_.idle_timeout_s = 30.0;
  }

  void Start() {
    encoder_ = std::make_unique<PixelEncoder>(64, 64, 16);
    plans_ =
        std::make_unique<DemoPlanSource>(config_.demos, config_.views, config_.horizon, *encoder_);
    service_ = std::make_unique<RewardService>(
        config_, *encoder_, *plans_,
        RewardService::Sinks{[this](const msg::Reward& r) {
                               std::lock_guard<std::mutex> lock(mutex_);
                               rewards_.push_back(r);
                             },
                             [this](const msg::Plan& p) {
                               std::lock_guard<std::mutex> lock(mutex_);
                               plans_seen_.push_back(p);
                             },
                             [this](const EpisodeKey& k) {
                               std::lock_guard<std::mutex> lock(mutex_);
                               closed_.push_back(k);
                             },
                             {}},
        [this] { return now_ns_.load(); });
  }

  static msg::Task MakeTask(const std::string& source, uint64_t episode) {
    msg::Task t;
    t.source = source;
    t.episode = episode;
    t.task_name = "drawer-open";
    t.text = "Open a drawer.";
    return t;
  }

  static msg::Observation MakeObs(const std::string& source, uint64_t episode, uint32_t step,
                                  uint64_t seed = 4, int steps = 24) {
    const SyntheticScene scene(seed);
    msg::Observation o =
        MakeObservation(source, episode, step, SyntheticScene::views(),
                        scene.Render(scene.ExpertState(static_cast<double>(step) / (steps - 1))));
    o.stamp_ns = 1000 + step;
    return o;
  }

  std::vector<msg::Reward> Rewards() {
    service_->Drain();
    std::lock_guard<std::mutex> lock(mutex_);
    return rewards_;
  }

  void Advance(double seconds) { now_ns_ += static_cast<int64_t>(seconds * 1e9); }

  static fs::path* demo_dir_;
  ServerConfig config_;
  std::unique_ptr<PixelEncoder> encoder_;
  std::unique_ptr<DemoPlanSource> plans_;
  std::unique_ptr<RewardService> service_;
  std::mutex mutex_;
  std::vector<msg::Reward> rewards_;
  std::vector<msg::Plan> plans_seen_;
  std::vector<EpisodeKey> closed_;
  std::atomic<int64_t> now_ns_{1'000'000'000};
};

fs::path* RewardServiceTest::demo_dir_ = nullptr;

// One Reward per Observation, in step order, equal to the core's offline computation on the
// same frames, and one Plan with H x views frames.
TEST_F(RewardServiceTest, ServesAnEpisodeLikeTheOfflineCore) {
  Start();
  service_->OnTask(MakeTask("env", 1));
  for (uint32_t t = 0; t < 24; ++t) service_->OnObservation(MakeObs("env", 1, t));
  const auto rewards = Rewards();
  ASSERT_EQ(rewards.size(), 24u);

  // Offline: the same plan (first observation as frame 0) and the same params.
  const PixelEncoder enc(64, 64, 16);
  auto encode = [&](const msg::Observation& o) {
    MultiViewLatent z;
    for (const auto& v : o.views) {
      RgbImage im(64, 64);
      im.pixels = v.data;
      z.push_back(enc.Encode(im));
    }
    return z;
  };
  const msg::Observation first = MakeObs("env", 1, 0);
  std::vector<RgbImage> first_images;
  for (const auto& v : first.views) {
    RgbImage im(64, 64);
    im.pixels = v.data;
    first_images.push_back(im);
  }
  const MultiViewLatent z0 = encode(first);
  const PlanFrames plan = plans_->MakePlan(PlanRequest{"drawer-open", "", 0, &first_images, &z0});
  EpisodeReward offline(plan.latents, ViewSet{config_.views, config_.WeightsFor("drawer-open")},
                        config_.ParamsFor("drawer-open"));
  for (uint32_t t = 0; t < 24; ++t) {
    const RewardComponents c = offline.Step(encode(MakeObs("env", 1, t)));
    ASSERT_EQ(rewards[t].status, Status::kOk) << rewards[t].message;
    EXPECT_EQ(rewards[t].step, t);
    EXPECT_DOUBLE_EQ(rewards[t].total, c.total);
    EXPECT_DOUBLE_EQ(rewards[t].dist, c.dist);
    EXPECT_DOUBLE_EQ(rewards[t].prog, c.prog);
    EXPECT_EQ(rewards[t].h_star, static_cast<uint32_t>(c.h_star));
    EXPECT_EQ(rewards[t].m, static_cast<uint32_t>(c.m));
    EXPECT_EQ(rewards[t].obs_stamp_ns, 1000 + t);
  }
  EXPECT_GT(rewards.back().m, 1u);  // the expert made progress
  ASSERT_EQ(plans_seen_.size(), 1u);
  EXPECT_EQ(plans_seen_[0].horizon, 8u);
  EXPECT_EQ(plans_seen_[0].frames.size(), 24u);
  EXPECT_EQ(service_->stats().rewards_ok, 24u);
}

// Observations that arrive before their Task are held and answered in order once it comes.
TEST_F(RewardServiceTest, HoldsObservationsUntilTask) {
  Start();
  for (uint32_t t = 0; t < 3; ++t) service_->OnObservation(MakeObs("env", 2, t));
  EXPECT_EQ(service_->stats().episodes_waiting, 1u);
  EXPECT_TRUE(Rewards().empty());
  Advance(1.0);
  service_->Tick();  // still within task_wait_s
  EXPECT_TRUE(Rewards().empty());
  service_->OnTask(MakeTask("env", 2));
  const auto rewards = Rewards();
  ASSERT_EQ(rewards.size(), 3u);
  for (uint32_t t = 0; t < 3; ++t) {
    EXPECT_EQ(rewards[t].step, t);
    EXPECT_EQ(rewards[t].status, Status::kOk);
  }
}

// Without a Task within task_wait_s, each held observation is answered UNKNOWN_EPISODE; a
// Task that comes later still starts the episode.
TEST_F(RewardServiceTest, UnknownEpisodeAfterTaskWait) {
  Start();
  service_->OnObservation(MakeObs("env", 3, 0));
  service_->OnObservation(MakeObs("env", 3, 1));
  Advance(2.5);
  service_->Tick();
  auto rewards = Rewards();
  ASSERT_EQ(rewards.size(), 2u);
  EXPECT_EQ(rewards[0].status, Status::kUnknownEpisode);
  EXPECT_NE(rewards[0].message.find("no Task"), std::string::npos);
  EXPECT_EQ(rewards[1].step, 1u);
  service_->OnTask(MakeTask("env", 3));
  service_->OnObservation(MakeObs("env", 3, 2));
  rewards = Rewards();
  ASSERT_EQ(rewards.size(), 3u);
  EXPECT_EQ(rewards[2].status, Status::kOk);
}

// After a restart (the state folder holds episodes at start) observations wait for their Tasks
// until restart_task_wait_s after the start, since the durable Tasks reach a restarted server
// only once their writers have rediscovered it; later, an episode the folder holds still waits
// restart_task_wait_s, any other task_wait_s. A server whose folder is empty is no restart.
TEST_F(RewardServiceTest, AfterARestartObservationsWaitLongerForTheirTasks) {
  const fs::path state =
      fs::temp_directory_path() / ("tevir_service_state_" + std::to_string(::getpid()));
  fs::remove_all(state);
  config_.state_dir = state.string();
  config_.restart_task_wait_s = 20.0;
  Start();  // an empty folder: a first start
  service_->OnObservation(MakeObs("env", 5, 0));
  Advance(2.5);
  service_->Tick();
  ASSERT_EQ(Rewards().size(), 1u);
  service_.reset();
  rewards_.clear();

  EpisodeStore(state.string()).Save(EpisodeKey{"env", 7}, SavedEpisode{});
  EpisodeStore(state.string()).Save(EpisodeKey{"env", 10}, SavedEpisode{});
  Start();                                        // a restart: the folder holds episodes
  service_->OnObservation(MakeObs("env", 7, 0));  // held before the restart
  service_->OnObservation(MakeObs("env", 8, 0));  // not
  Advance(2.5);
  service_->Tick();
  EXPECT_TRUE(Rewards().empty()) << "answered within the restart's wait";
  Advance(17.0);  // 19.5 s after the start
  service_->Tick();
  EXPECT_TRUE(Rewards().empty());
  Advance(1.0);  // 20.5 s
  service_->Tick();
  auto rewards = Rewards();
  ASSERT_EQ(rewards.size(), 2u);
  for (const msg::Reward& r : rewards) {
    EXPECT_EQ(r.status, Status::kUnknownEpisode);
    EXPECT_NE(r.message.find("within 20"), std::string::npos) << r.message;
  }
  // After the restart's window: the usual wait, and the longer one for a held episode.
  service_->OnObservation(MakeObs("env", 9, 0));
  service_->OnObservation(MakeObs("env", 10, 0));
  Advance(2.5);
  service_->Tick();
  rewards = Rewards();
  ASSERT_EQ(rewards.size(), 3u);
  EXPECT_EQ(rewards[2].episode, 9u);
  Advance(18.0);
  service_->Tick();
  rewards = Rewards();
  ASSERT_EQ(rewards.size(), 4u);
  EXPECT_EQ(rewards[3].episode, 10u);
  EXPECT_EQ(rewards[3].status, Status::kUnknownEpisode);
  service_.reset();
  fs::remove_all(state);
}

// Repeated and out-of-order steps are refused; the episode goes on afterwards.
TEST_F(RewardServiceTest, StepOrder) {
  Start();
  service_->OnTask(MakeTask("env", 4));
  service_->OnObservation(MakeObs("env", 4, 0));
  service_->OnObservation(MakeObs("env", 4, 1));
  service_->OnObservation(MakeObs("env", 4, 1));  // repeated
  service_->OnObservation(MakeObs("env", 4, 0));  // old
  service_->OnObservation(MakeObs("env", 4, 3));  // a gap is allowed
  const auto rewards = Rewards();
  ASSERT_EQ(rewards.size(), 5u);
  EXPECT_EQ(rewards[2].status, Status::kStepOutOfOrder);
  EXPECT_NE(rewards[2].message.find("last answered step was 1"), std::string::npos);
  EXPECT_EQ(rewards[3].status, Status::kStepOutOfOrder);
  EXPECT_EQ(rewards[4].status, Status::kOk);
}

// Every kind of malformed observation gets its status, and the next good one is served.
TEST_F(RewardServiceTest, MalformedInputKeepsServing) {
  Start();
  service_->OnTask(MakeTask("env", 5));
  msg::Observation o = MakeObs("env", 5, 0);
  o.views[0].width = 32;  // size does not match the bytes
  service_->OnObservation(o);
  o = MakeObs("env", 5, 1);
  o.views.pop_back();
  service_->OnObservation(o);
  o = MakeObs("env", 5, 2);
  o.has_sparse = true;
  o.sparse_reward = NAN;
  service_->OnObservation(o);
  o = MakeObs("env", 5, 3);
  o.views[1].data.resize(2 << 20);
  service_->OnObservation(o);
  service_->OnObservation(MakeObs("env", 5, 4));
  const auto rewards = Rewards();
  ASSERT_EQ(rewards.size(), 5u);
  EXPECT_EQ(rewards[0].status, Status::kBadImage);
  EXPECT_EQ(rewards[1].status, Status::kMissingView);
  EXPECT_NE(rewards[1].message.find("no view 'close'"), std::string::npos);
  EXPECT_EQ(rewards[2].status, Status::kBadValue);
  EXPECT_EQ(rewards[3].status, Status::kTooLarge);
  EXPECT_EQ(rewards[4].status, Status::kOk);
  EXPECT_EQ(rewards[4].m, 1u);  // the plan was built from the first good observation
}

// After the last step, and after idle eviction, observations get EPISODE_ENDED.
TEST_F(RewardServiceTest, EndedAndEvictedEpisodes) {
  Start();
  service_->OnTask(MakeTask("env", 6));
  msg::Observation last = MakeObs("env", 6, 0);
  last.last = true;
  service_->OnObservation(last);
  service_->Drain();
  service_->OnObservation(MakeObs("env", 6, 1));
  service_->OnTask(MakeTask("env", 7));
  service_->OnObservation(MakeObs("env", 7, 0));
  service_->Drain();
  Advance(31.0);
  service_->Tick();
  service_->Drain();  // eviction runs on the episode's worker
  EXPECT_EQ(service_->stats().episodes_active, 0u);
  EXPECT_EQ(closed_.size(), 2u);
  service_->OnObservation(MakeObs("env", 7, 1));
  // Episodes 6 and 7 run on different workers: compare answers per episode.
  std::map<uint64_t, std::vector<msg::Reward>> by_episode;
  for (const auto& r : Rewards()) by_episode[r.episode].push_back(r);
  ASSERT_EQ(by_episode[6].size(), 2u);
  ASSERT_EQ(by_episode[7].size(), 2u);
  EXPECT_EQ(by_episode[6][0].status, Status::kOk);
  EXPECT_EQ(by_episode[6][1].status, Status::kEpisodeEnded);
  EXPECT_NE(by_episode[6][1].message.find("ended at step 0"), std::string::npos);
  EXPECT_EQ(by_episode[7][0].status, Status::kOk);
  EXPECT_EQ(by_episode[7][1].status, Status::kEpisodeEnded);
  EXPECT_NE(by_episode[7][1].message.find("evicted"), std::string::npos);
}

// Per-episode overrides change the reward; invalid ones are answered BAD_VALUE.
TEST_F(RewardServiceTest, TaskOverrides) {
  // Per-frame thresholds that nothing passes: the Task's one θ must replace them too.
  config_.tasks["drawer-open"].params.theta_frames.assign(config_.horizon, 2.0);
  Start();
  msg::Task t = MakeTask("env", 8);
  t.overrides.has_theta = true;
  t.overrides.theta = -1.0;  // every frame unlocks at once
  t.overrides.has_alpha = true;
  t.overrides.alpha = 1.0;
  service_->OnTask(t);
  msg::Task bad = MakeTask("env", 9);
  bad.overrides.has_alpha = true;
  bad.overrides.alpha = NAN;
  service_->OnTask(bad);
  msg::Task unknown_view = MakeTask("env", 10);
  unknown_view.overrides.weights = {{"wrist", 1.0}};
  service_->OnTask(unknown_view);
  for (uint32_t s = 0; s < 3; ++s) service_->OnObservation(MakeObs("env", 8, s));
  service_->OnObservation(MakeObs("env", 9, 0));
  service_->OnObservation(MakeObs("env", 10, 0));
  service_->OnTask(MakeTask("env", 11));  // no override: the config's θ_h hold M at 1
  for (uint32_t s = 0; s < 3; ++s) service_->OnObservation(MakeObs("env", 11, s));
  const auto rewards = Rewards();
  std::map<uint64_t, std::vector<msg::Reward>> by_episode;
  for (const auto& r : rewards) by_episode[r.episode].push_back(r);
  ASSERT_EQ(by_episode[8].size(), 3u);
  EXPECT_EQ(by_episode[8][2].m, 3u);
  // α = 1 and θ = -1 (the final-frame indicator is always on): prog = h* + 1.
  EXPECT_DOUBLE_EQ(by_episode[8][2].prog, static_cast<double>(by_episode[8][2].h_star) + 1.0);
  EXPECT_EQ(by_episode[9][0].status, Status::kBadValue);
  EXPECT_NE(by_episode[9][0].message.find("alpha"), std::string::npos);
  EXPECT_EQ(by_episode[10][0].status, Status::kBadValue);
  EXPECT_NE(by_episode[10][0].message.find("wrist"), std::string::npos);
  ASSERT_EQ(by_episode[11].size(), 3u);
  EXPECT_EQ(by_episode[11][2].m, 1u);
  EXPECT_EQ(by_episode[11][2].prog, 0.0);
}

// TeViR+ is chosen per task (config) and per episode (the Task's override): then the
// observation's sparse reward replaces the final-frame indicator in r_prog.
TEST_F(RewardServiceTest, TevirPlusPerTaskAndPerEpisode) {
  config_.tasks["button-press"].params.use_sparse = true;
  Start();
  msg::Task plain = MakeTask("env", 20);  // drawer-open: TeViR
  msg::Task per_episode = MakeTask("env", 21);
  per_episode.overrides.has_use_sparse = true;
  per_episode.overrides.use_sparse = true;
  msg::Task per_task = MakeTask("env", 22);
  per_task.task_name = "button-press";
  for (const msg::Task& t : {plain, per_episode, per_task}) service_->OnTask(t);
  for (uint64_t e : {20, 21, 22}) {
    msg::Observation o = MakeObs("env", e, 0);
    o.has_sparse = true;
    o.sparse_reward = 0.75;
    service_->OnObservation(o);
  }
  std::map<uint64_t, msg::Reward> by_episode;
  for (const auto& r : Rewards()) by_episode[r.episode] = r;
  ASSERT_EQ(by_episode.size(), 3u);
  EXPECT_FALSE(by_episode[20].used_sparse);
  for (uint64_t e : {21, 22}) {
    const msg::Reward& r = by_episode[e];
    ASSERT_EQ(r.status, Status::kOk) << r.message;
    EXPECT_TRUE(r.used_sparse) << e;
    EXPECT_DOUBLE_EQ(
        r.prog, config_.ParamsFor(e == 22 ? "button-press" : "drawer-open").alpha * r.h_star + 0.75)
        << e;
  }
}

// At max_episodes (counting episodes that have observations) a new episode is answered BUSY;
// existing ones keep being served, and Task-only episodes do not count.
TEST_F(RewardServiceTest, BusyAtCapacity) {
  config_.max_episodes = 2;
  Start();
  for (const char* s : {"a", "b", "c", "d"}) service_->OnTask(MakeTask(s, 1));
  service_->OnObservation(MakeObs("a", 1, 0));
  service_->OnObservation(MakeObs("b", 1, 0));
  service_->OnObservation(MakeObs("c", 1, 0));
  service_->OnObservation(MakeObs("a", 1, 1));
  auto rewards = Rewards();
  ASSERT_EQ(rewards.size(), 4u);
  for (const auto& r : rewards) {
    EXPECT_EQ(r.status, r.source == "c" ? Status::kBusy : Status::kOk) << r.source;
  }
  // When an episode ends, the next one is admitted (its Task was kept).
  msg::Observation last = MakeObs("a", 1, 2);
  last.last = true;
  service_->OnObservation(last);
  service_->Drain();
  service_->OnObservation(MakeObs("d", 1, 0));
  rewards = Rewards();
  ASSERT_EQ(rewards.size(), 6u);
  EXPECT_EQ(rewards.back().source, "d");
  EXPECT_EQ(rewards.back().status, Status::kOk);
}

// Observations after the last step are answered EPISODE_ENDED in order, after the steps
// queued before them, and the closed-episode sink fires once.
TEST_F(RewardServiceTest, AnswersAfterLastStepStayInOrder) {
  config_.workers = 1;
  Start();
  service_->OnTask(MakeTask("env", 11));
  for (uint32_t t = 0; t < 6; ++t) {
    msg::Observation o = MakeObs("env", 11, t);
    o.last = (t == 3);
    service_->OnObservation(o);
  }
  const auto rewards = Rewards();
  ASSERT_EQ(rewards.size(), 6u);
  for (uint32_t t = 0; t < 6; ++t) {
    EXPECT_EQ(rewards[t].step, t);
    EXPECT_EQ(rewards[t].status, t <= 3 ? Status::kOk : Status::kEpisodeEnded);
  }
  ASSERT_EQ(closed_.size(), 1u);
  EXPECT_EQ(closed_[0].episode, 11u);
}

// Observations still waiting for their Task are answered when the server shuts down.
TEST_F(RewardServiceTest, ShutdownAnswersHeldObservations) {
  Start();
  service_->OnObservation(MakeObs("env", 12, 0));
  service_->Shutdown();
  const auto rewards = Rewards();
  ASSERT_EQ(rewards.size(), 1u);
  EXPECT_EQ(rewards[0].status, Status::kUnknownEpisode);
  EXPECT_NE(rewards[0].message.find("stopping"), std::string::npos);
}

// β > 0 is refused while the learned RND is not there, instead of silently giving 0.
TEST_F(RewardServiceTest, BetaNeedsRnd) {
  Start();
  msg::Task t = MakeTask("env", 13);
  t.overrides.has_beta = true;
  t.overrides.beta = 0.5;
  service_->OnTask(t);
  service_->OnObservation(MakeObs("env", 13, 0));
  const auto rewards = Rewards();
  ASSERT_EQ(rewards.size(), 1u);
  EXPECT_EQ(rewards[0].status, Status::kBadValue);
  EXPECT_NE(rewards[0].message.find("RND"), std::string::npos);
}

// Many sources at once, fed from several threads: every observation is answered exactly once
// and each episode's answers come in step order.
TEST_F(RewardServiceTest, ConcurrentEpisodes) {
  config_.workers = 3;
  Start();
  constexpr int kSources = 12;
  constexpr uint32_t kSteps = 16;
  std::vector<std::thread> threads;
  for (int s = 0; s < kSources; ++s) {
    threads.emplace_back([this, s] {
      const std::string source = "worker-" + std::to_string(s);
      service_->OnTask(MakeTask(source, 1));
      for (uint32_t t = 0; t < kSteps; ++t) {
        service_->OnObservation(MakeObs(source, 1, t, static_cast<uint64_t>(s), kSteps));
      }
    });
  }
  for (auto& th : threads) th.join();
  const auto rewards = Rewards();
  ASSERT_EQ(rewards.size(), static_cast<size_t>(kSources) * kSteps);
  std::map<std::string, std::vector<uint32_t>> steps;
  for (const auto& r : rewards) {
    EXPECT_EQ(r.status, Status::kOk) << r.message;
    steps[r.source].push_back(r.step);
  }
  ASSERT_EQ(steps.size(), static_cast<size_t>(kSources));
  for (const auto& [source, seq] : steps) {
    ASSERT_EQ(seq.size(), kSteps) << source;
    for (uint32_t t = 0; t < kSteps; ++t) EXPECT_EQ(seq[t], t) << source;
  }
  EXPECT_EQ(service_->stats().plans, static_cast<uint64_t>(kSources));
}

}  // namespace
}  // namespace tevir

namespace tevir {
namespace {

// A plan source that blocks the plans of task "slow" until opened, and fails those of task
// "broken"; other tasks get the wrapped source's plans.
class GatedPlanSource final : public PlanSource {
 public:
  explicit GatedPlanSource(const PlanSource& inner) : inner_(inner) {}
  int horizon() const override { return inner_.horizon(); }
  PlanFrames MakePlan(const PlanRequest& request) const override {
    if (request.task_name == "broken") throw InvalidArgument("this plan always fails");
    if (request.task_name == "slow") {
      std::unique_lock<std::mutex> lock(mutex_);
      opened_.wait(lock, [this] { return open_; });
    }
    return inner_.MakePlan(request);
  }
  void Open() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      open_ = true;
    }
    opened_.notify_all();
  }

 private:
  const PlanSource& inner_;
  mutable std::mutex mutex_;
  mutable std::condition_variable opened_;
  bool open_ = false;
};

#ifdef __linux__
// The nice value of each of this process's threads (/proc/self/task/*/stat, field 19).
std::vector<int> ThreadNiceValues() {
  std::vector<int> values;
  for (const auto& task : fs::directory_iterator("/proc/self/task")) {
    std::ifstream in(task.path() / "stat");
    std::string stat((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const size_t paren = stat.rfind(')');  // the thread's name may hold spaces
    if (paren == std::string::npos) continue;
    std::istringstream fields(stat.substr(paren + 1));
    std::string field;
    for (int i = 3; i <= 19 && fields >> field; ++i) {
      if (i == 19) values.push_back(std::stoi(field));
    }
  }
  return values;
}

// plan_nice makes the plan threads, and only them, that much nicer than the process.
TEST_F(RewardServiceTest, PlanNiceLowersOnlyThePlanThreadsPriority) {
  errno = 0;
  const int base = getpriority(PRIO_PROCESS, 0);
  ASSERT_EQ(errno, 0);
  if (base > 12) GTEST_SKIP() << "the process already runs at nice " << base;
  config_.plan_workers = 2;
  config_.plan_nice = 7;
  const auto nicer = [&] {
    const std::vector<int> v = ThreadNiceValues();
    return std::count(v.begin(), v.end(), base + 7);
  };
  ASSERT_EQ(nicer(), 0);
  Start();
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (nicer() < 2 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_EQ(nicer(), 2);  // the two plan threads; the two workers and this one keep base
  const std::vector<int> all = ThreadNiceValues();
  EXPECT_GE(std::count(all.begin(), all.end(), base), 3);
  service_.reset();
}
#endif

class PlanPoolTest : public RewardServiceTest {
 protected:
  void StartGated() {
    config_.workers = 1;  // every episode on the same worker
    config_.plan_workers = 2;
    encoder_ = std::make_unique<PixelEncoder>(64, 64, 16);
    plans_ =
        std::make_unique<DemoPlanSource>(config_.demos, config_.views, config_.horizon, *encoder_);
    gated_ = std::make_unique<GatedPlanSource>(*plans_);
    service_ = std::make_unique<RewardService>(
        config_, *encoder_, *gated_,
        RewardService::Sinks{[this](const msg::Reward& r) {
                               {
                                 std::lock_guard<std::mutex> lock(mutex_);
                                 rewards_.push_back(r);
                               }
                               arrived_.notify_all();
                             },
                             [this](const msg::Plan& p) {
                               std::lock_guard<std::mutex> lock(mutex_);
                               plans_seen_.push_back(p);
                             },
                             {},
                             {}},
        [this] { return now_ns_.load(); });
  }
  msg::Task TaskOf(const std::string& source, const std::string& name) {
    msg::Task t = MakeTask(source, 1);
    t.task_name = name;
    return t;
  }
  // Rewards of one source, in arrival order.
  std::vector<msg::Reward> Of(const std::string& source) {
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<msg::Reward> out;
    for (const msg::Reward& r : rewards_) {
      if (r.source == source) out.push_back(r);
    }
    return out;
  }
  void TearDown() override {
    if (gated_) gated_->Open();  // never leave a plan thread blocked
    service_.reset();
  }

  std::unique_ptr<GatedPlanSource> gated_;
  std::condition_variable arrived_;
};

// While one episode's plan is being generated, another episode on the same worker keeps
// getting rewards; the waiting episode's observations are then answered in step order.
TEST_F(PlanPoolTest, PlanDoesNotBlockOtherEpisodes) {
  StartGated();
  service_->OnTask(TaskOf("a", "slow"));
  service_->OnTask(TaskOf("b", "drawer-open"));
  for (uint32_t t = 0; t < 5; ++t) service_->OnObservation(MakeObs("a", 1, t));
  for (uint32_t t = 0; t < 5; ++t) service_->OnObservation(MakeObs("b", 1, t));
  {
    std::unique_lock<std::mutex> lock(mutex_);
    const bool all_b = arrived_.wait_for(lock, std::chrono::seconds(20), [this] {
      int n = 0;
      for (const msg::Reward& r : rewards_) n += r.source == "b";
      return n == 5;
    });
    ASSERT_TRUE(all_b) << "episode b was held up by a's plan";
  }
  EXPECT_TRUE(Of("a").empty());
  // b's plan thread counts itself done just after it hands b back to the worker, so b's
  // rewards can come a moment before the count drops to a's plan alone.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (service_->stats().plans_pending != 1u && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  EXPECT_EQ(service_->stats().plans_pending, 1u);
  gated_->Open();
  service_->Drain();
  const auto a = Of("a");
  ASSERT_EQ(a.size(), 5u);
  for (uint32_t t = 0; t < 5; ++t) {
    EXPECT_EQ(a[t].step, t);
    EXPECT_EQ(a[t].status, Status::kOk) << a[t].message;
  }
  EXPECT_EQ(service_->stats().plans_pending, 0u);
  std::lock_guard<std::mutex> lock(mutex_);
  EXPECT_EQ(plans_seen_.size(), 2u);
}

// Observations parked behind a plan are bounded: beyond max_pending_per_episode they are
// answered BUSY, in order, once the plan is ready.
TEST_F(PlanPoolTest, ParkedObservationsAreBounded) {
  config_.max_pending_per_episode = 3;
  StartGated();
  service_->OnTask(TaskOf("a", "slow"));
  for (uint32_t t = 0; t < 6; ++t) service_->OnObservation(MakeObs("a", 1, t));
  gated_->Open();
  service_->Drain();
  const auto a = Of("a");
  ASSERT_EQ(a.size(), 6u);
  for (uint32_t t = 0; t < 6; ++t) {
    EXPECT_EQ(a[t].step, t);
    EXPECT_EQ(a[t].status, t < 3 ? Status::kOk : Status::kBusy) << t << " " << a[t].message;
  }
}

// A failing plan answers PLAN_FAILED for every observation that asked for it, in order, and
// the episode still ends at its last step.
TEST_F(PlanPoolTest, FailedPlanIsAnsweredInOrder) {
  StartGated();
  service_->OnTask(TaskOf("a", "broken"));
  for (uint32_t t = 0; t < 3; ++t) {
    msg::Observation o = MakeObs("a", 1, t);
    o.last = t == 2;
    service_->OnObservation(o);
  }
  service_->Drain();
  const auto a = Of("a");
  ASSERT_EQ(a.size(), 3u);
  for (uint32_t t = 0; t < 3; ++t) {
    EXPECT_EQ(a[t].step, t);
    EXPECT_EQ(a[t].status, Status::kPlanFailed);
    EXPECT_NE(a[t].message.find("always fails"), std::string::npos) << a[t].message;
  }
  service_->OnObservation(MakeObs("a", 1, 3));
  service_->Drain();
  EXPECT_EQ(Of("a").back().status, Status::kEpisodeEnded);
}

}  // namespace
}  // namespace tevir

namespace tevir {
namespace {

// Backpressure: with the worker held up, observations beyond max_queue_per_worker are answered
// BUSY (their images are not kept), in step order with the others, once the worker moves on.
TEST_F(RewardServiceTest, FullWorkerQueueAnswersBusy) {
  config_.workers = 1;
  config_.max_queue_per_worker = 2;
  encoder_ = std::make_unique<PixelEncoder>(64, 64, 16);
  plans_ =
      std::make_unique<DemoPlanSource>(config_.demos, config_.views, config_.horizon, *encoder_);
  std::mutex gate_mutex;
  std::condition_variable gate;
  bool open = false;
  service_ = std::make_unique<RewardService>(
      config_, *encoder_, *plans_,
      RewardService::Sinks{[&](const msg::Reward& r) {
                             {
                               // Step 1's reward holds the worker until the test opens the gate.
                               std::unique_lock<std::mutex> lock(gate_mutex);
                               gate.wait(lock, [&] { return open || r.step != 1; });
                             }
                             std::lock_guard<std::mutex> lock(mutex_);
                             rewards_.push_back(r);
                           },
                           {},
                           {},
                           {}},
      [this] { return now_ns_.load(); });
  service_->OnTask(MakeTask("env", 30));
  service_->OnObservation(MakeObs("env", 30, 0));  // builds the plan
  service_->Drain();
  service_->OnObservation(MakeObs("env", 30, 1));  // the worker takes it and blocks in the sink
  while (service_->stats().queue_depth != 0) std::this_thread::yield();
  for (uint32_t t = 2; t < 7; ++t) {
    msg::Observation o = MakeObs("env", 30, t);
    o.last = (t == 6);
    service_->OnObservation(o);
  }
  {
    std::lock_guard<std::mutex> lock(gate_mutex);
    open = true;
  }
  gate.notify_all();
  const auto rewards = Rewards();
  ASSERT_EQ(rewards.size(), 7u);
  for (uint32_t t = 0; t < 7; ++t) {
    EXPECT_EQ(rewards[t].step, t);
    EXPECT_EQ(rewards[t].status, t <= 3 ? Status::kOk : Status::kBusy) << t;
  }
  EXPECT_NE(rewards[6].message.find("queue full"), std::string::npos) << rewards[6].message;

  // The refused last step did not end the episode: sent again, the refused steps are answered,
  // and the last one ends it.
  for (uint32_t t = 4; t < 7; ++t) {
    msg::Observation o = MakeObs("env", 30, t);
    o.last = (t == 6);
    service_->OnObservation(o);
    service_->Drain();
  }
  service_->OnObservation(MakeObs("env", 30, 7));
  const auto again = Rewards();
  ASSERT_EQ(again.size(), 11u);
  for (uint32_t t = 4; t < 7; ++t) {
    EXPECT_EQ(again[7 + t - 4].step, t);
    EXPECT_EQ(again[7 + t - 4].status, Status::kOk) << again[7 + t - 4].message;
  }
  EXPECT_EQ(again[10].status, Status::kEpisodeEnded);
}

}  // namespace
}  // namespace tevir

namespace tevir {
namespace {

// New episodes go to the worker holding the fewest, whatever their keys hash to: eight episodes
// whose keys all hash alike (the old pinning put them on one thread) split 4/4 over two
// workers, and each is still answered in step order.
TEST_F(RewardServiceTest, NewEpisodesGoToTheLeastLoadedWorker) {
  config_.workers = 2;
  Start();
  std::vector<EpisodeKey> keys;
  for (uint64_t e = 0; keys.size() < 8; ++e) {
    const EpisodeKey key{"balanced", e};
    if (EpisodeKeyHash()(key) % 2 == 0) keys.push_back(key);
  }
  for (const EpisodeKey& k : keys) service_->OnTask(MakeTask(k.source, k.episode));
  EXPECT_EQ(service_->stats().worker_episodes, (std::vector<uint32_t>{4, 4}));
  for (uint32_t t = 0; t < 4; ++t) {
    for (const EpisodeKey& k : keys) service_->OnObservation(MakeObs(k.source, k.episode, t));
  }
  const auto rewards = Rewards();
  ASSERT_EQ(rewards.size(), keys.size() * 4);
  std::map<uint64_t, std::vector<uint32_t>> steps;
  for (const auto& r : rewards) {
    EXPECT_EQ(r.status, Status::kOk) << r.message;
    steps[r.episode].push_back(r.step);
  }
  for (const auto& [episode, seq] : steps) {
    EXPECT_EQ(seq, (std::vector<uint32_t>{0, 1, 2, 3})) << episode;
  }
  // An ended episode's key keeps its worker: the refusal of a late step comes after the steps.
  msg::Observation last = MakeObs(keys[0].source, keys[0].episode, 4);
  last.last = true;
  service_->OnObservation(last);
  ASSERT_EQ(Rewards().size(), keys.size() * 4 + 1);  // ended now: a late step meets its stub
  service_->OnObservation(MakeObs(keys[0].source, keys[0].episode, 5));
  const auto after = Rewards();
  ASSERT_EQ(after.size(), keys.size() * 4 + 2);
  EXPECT_EQ(after[after.size() - 2].status, Status::kOk);
  EXPECT_EQ(after.back().status, Status::kEpisodeEnded);
  EXPECT_EQ(service_->stats().worker_episodes[0] + service_->stats().worker_episodes[1], 7u);
}

}  // namespace
}  // namespace tevir
