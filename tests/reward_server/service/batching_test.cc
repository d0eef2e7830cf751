// The reward service's batches (issue 17): observations encoded together across episodes,
// plans of waiting episodes made together, and plan images decoded after the episode goes on,
// and only where someone reads the Plans.

#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "base/check.h"
#include "clients/observation.h"
#include "clients/synthetic_scene.h"
#include "reward_server/model/demo_plan_source.h"
#include "reward_server/service/reward_service.h"

namespace tevir {
namespace {

namespace fs = std::filesystem;
using msg::Status;

// A gate a test opens; Wait blocks until then.
class Gate {
 public:
  void Wait() {
    std::unique_lock<std::mutex> lock(mutex_);
    ++waiting_;
    opened_.wait(lock, [this] { return open_; });
    --waiting_;
  }
  int waiting() {
    std::lock_guard<std::mutex> lock(mutex_);
    return waiting_;
  }
  void Open() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      open_ = true;
    }
    opened_.notify_all();
  }
  void Close() {
    std::lock_guard<std::mutex> lock(mutex_);
    open_ = false;
  }

 private:
  std::mutex mutex_;
  std::condition_variable opened_;
  bool open_ = false;
  int waiting_ = 0;
};

// The pixel encoder, counting the observations of each EncodeBatch call.
class CountingEncoder final : public ImageEncoder {
 public:
  CountingEncoder() : inner_(64, 64, 16) {}
  std::string id() const override { return inner_.id(); }
  int input_width() const override { return 64; }
  int input_height() const override { return 64; }
  int latent_dim() const override { return inner_.latent_dim(); }
  Eigen::VectorXf Encode(const RgbImage& image) const override { return inner_.Encode(image); }
  std::vector<MultiViewLatent> EncodeBatch(
      const std::vector<std::vector<const RgbImage*>>& observations) const override {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      batches_.push_back(static_cast<int>(observations.size()));
    }
    return ImageEncoder::EncodeBatch(observations);
  }
  std::vector<int> batches() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return batches_;
  }

 private:
  PixelEncoder inner_;
  mutable std::mutex mutex_;
  mutable std::vector<int> batches_;
};

// The demo plans, with: the batch sizes MakePlans was asked for; task "slow" blocked until
// `slow` opens; task "broken" failing; and, for latents-only requests, images left to
// AddImages, which waits for `images` to open.
class TestPlanSource final : public PlanSource {
 public:
  explicit TestPlanSource(const PlanSource& inner) : inner_(inner) {}
  int horizon() const override { return inner_.horizon(); }
  PlanFrames MakePlan(const PlanRequest& request) const override {
    if (request.task_name == "broken") throw InvalidArgument("this plan always fails");
    if (request.task_name == "slow") slow.Wait();
    PlanFrames plan = inner_.MakePlan(request);
    if (!request.with_images && defer_images) plan.images.clear();
    return plan;
  }
  std::vector<PlanFrames> MakePlans(const std::vector<PlanRequest>& requests) const override {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      batches_.push_back(static_cast<int>(requests.size()));
    }
    return PlanSource::MakePlans(requests);
  }
  void AddImages(const PlanRequest& request, PlanFrames* plan) const override {
    images.Wait();
    ++images_made;
    PlanRequest whole = request;
    whole.with_images = true;
    plan->images = inner_.MakePlan(whole).images;
  }
  std::vector<int> batches() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return batches_;
  }

  bool defer_images = false;
  mutable std::atomic<int> images_made{0};
  mutable Gate slow;
  mutable Gate images;

 private:
  const PlanSource& inner_;
  mutable std::mutex mutex_;
  mutable std::vector<int> batches_;
};

class BatchingTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    demo_dir_ = new fs::path(fs::temp_directory_path() /
                             ("tevir_batching_demo_" + std::to_string(::getpid())));
    SaveDemonstration(demo_dir_->string(), SyntheticScene(0).ExpertDemo(24));
  }
  static void TearDownTestSuite() {
    fs::remove_all(*demo_dir_);
    delete demo_dir_;
  }
  void SetUp() override {
    config_.demos = {{"", demo_dir_->string()}};
    config_.workers = 1;  // every episode on one worker, so its queue holds them all
    config_.plan_workers = 1;
  }
  void TearDown() override {
    if (plans_) {
      plans_->slow.Open();  // never leave a thread blocked
      plans_->images.Open();
    }
    sink_gate_.Open();
    service_.reset();
  }

  void Start() {
    demo_ =
        std::make_unique<DemoPlanSource>(config_.demos, config_.views, config_.horizon, pixels_);
    plans_ = std::make_unique<TestPlanSource>(*demo_);
    plans_->defer_images = defer_images_;
    service_ = std::make_unique<RewardService>(
        config_, encoder_, *plans_,
        RewardService::Sinks{[this](const msg::Reward& r) {
                               if (block_first_ && r.step == block_step_) {
                                 {
                                   std::lock_guard<std::mutex> lock(mutex_);
                                   in_sink_ = true;
                                 }
                                 arrived_.notify_all();
                                 sink_gate_.Wait();
                               }
                               {
                                 std::lock_guard<std::mutex> lock(mutex_);
                                 rewards_.push_back(r);
                                 events_.push_back("reward " + std::to_string(r.step));
                               }
                               arrived_.notify_all();
                             },
                             [this](const msg::Plan& p) {
                               std::lock_guard<std::mutex> lock(mutex_);
                               plans_seen_.push_back(p);
                               events_.push_back("plan");
                             },
                             [this](const EpisodeKey& k) {
                               std::lock_guard<std::mutex> lock(mutex_);
                               events_.push_back("closed " + k.source);
                             },
                             [this](const std::string& s) { return s != unread_source_; }},
        [] { return int64_t{1'000'000'000}; });
  }

  static msg::Task TaskOf(const std::string& source, const std::string& name = "drawer-open") {
    msg::Task t;
    t.source = source;
    t.episode = 1;
    t.task_name = name;
    t.text = "Open a drawer.";
    return t;
  }
  static msg::Observation Obs(const std::string& source, uint32_t step, uint64_t seed = 4) {
    const SyntheticScene scene(seed);
    msg::Observation o =
        MakeObservation(source, 1, step, SyntheticScene::views(),
                        scene.Render(scene.ExpertState(static_cast<double>(step % 24) / 23.0)));
    o.stamp_ns = 1000 + step;
    return o;
  }
  // Waits (bounded) until `pred` holds under the mutex.
  template <typename Pred>
  bool WaitFor(Pred pred) {
    std::unique_lock<std::mutex> lock(mutex_);
    return arrived_.wait_for(lock, std::chrono::seconds(20), pred);
  }
  std::vector<msg::Reward> Of(const std::string& source) {
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<msg::Reward> out;
    for (const msg::Reward& r : rewards_) {
      if (r.source == source) out.push_back(r);
    }
    return out;
  }

  static fs::path* demo_dir_;
  ServerConfig config_;
  PixelEncoder pixels_{64, 64, 16};
  CountingEncoder encoder_;
  std::unique_ptr<DemoPlanSource> demo_;
  std::unique_ptr<TestPlanSource> plans_;
  std::unique_ptr<RewardService> service_;
  bool defer_images_ = false;
  std::string unread_source_;  // plan_wanted answers false for this source
  bool block_first_ = false;
  uint32_t block_step_ = 1;
  bool in_sink_ = false;
  Gate sink_gate_;
  std::mutex mutex_;
  std::condition_variable arrived_;
  std::vector<msg::Reward> rewards_;
  std::vector<msg::Plan> plans_seen_;
  std::vector<std::string> events_;
};

fs::path* BatchingTest::demo_dir_ = nullptr;

// Observations queued for one worker are encoded together, and each is answered as it would
// have been alone: same values, same order, a bad one refused without touching the others.
TEST_F(BatchingTest, QueuedObservationsAreEncodedTogetherAndAnsweredAsAlone) {
  const std::vector<std::string> sources = {"a", "b", "c"};
  // The reference: the same observations, encoded one at a time.
  std::map<std::string, std::vector<msg::Reward>> alone;
  auto play = [&](bool batched) {
    rewards_.clear();
    config_.encode_batch = batched ? 8 : 1;
    block_first_ = true;
    in_sink_ = false;
    Start();
    for (const std::string& s : sources) {
      service_->OnTask(TaskOf(s));
      service_->OnObservation(Obs(s, 0));
    }
    service_->Drain();  // the plans are made; every step from now on is a plain reward
    // Step 1 of "a" holds the worker in the reward sink while the rest queue up behind it.
    service_->OnObservation(Obs("a", 1));
    EXPECT_TRUE(WaitFor([this] { return in_sink_; }));
    service_->OnObservation(Obs("b", 1));
    service_->OnObservation(Obs("c", 1));
    for (uint32_t t = 2; t < 10; ++t) {
      for (const std::string& s : sources) {
        msg::Observation o = Obs(s, t);
        if (s == "b" && t == 5) o.views[1].data.resize(10);  // a broken view
        service_->OnObservation(std::move(o));
      }
    }
    sink_gate_.Open();
    service_->Drain();
    std::map<std::string, std::vector<msg::Reward>> out;
    for (const std::string& s : sources) out[s] = Of(s);
    service_.reset();
    sink_gate_.Close();
    return out;
  };
  alone = play(false);
  EXPECT_TRUE(encoder_.batches().empty());
  const auto together = play(true);
  const std::vector<int> batches = encoder_.batches();
  ASSERT_FALSE(batches.empty());
  EXPECT_GT(*std::max_element(batches.begin(), batches.end()), 1);
  EXPECT_LE(*std::max_element(batches.begin(), batches.end()), 8);
  for (const std::string& s : sources) {
    ASSERT_EQ(together.at(s).size(), alone.at(s).size()) << s;
    for (size_t i = 0; i < alone.at(s).size(); ++i) {
      const msg::Reward& x = together.at(s)[i];
      const msg::Reward& y = alone.at(s)[i];
      EXPECT_EQ(x.step, y.step) << s << " " << i;
      EXPECT_EQ(x.status, y.status) << s << " step " << y.step << ": " << x.message;
      EXPECT_EQ(x.message, y.message);
      EXPECT_DOUBLE_EQ(x.total, y.total) << s << " step " << y.step;
      EXPECT_EQ(x.m, y.m);
    }
  }
  // The broken view was refused in its turn; b's later steps were answered.
  const auto& b = together.at("b");
  const auto bad =
      std::find_if(b.begin(), b.end(), [](const msg::Reward& r) { return r.step == 5; });
  ASSERT_NE(bad, b.end());
  EXPECT_EQ(bad->status, Status::kBadImage) << bad->message;
  EXPECT_EQ(b.back().step, 9u);
  EXPECT_EQ(b.back().status, Status::kOk);
}

// The plans of episodes that wait at once are made in one batch; when one of them cannot be
// made, the batch is made again one by one, so only that episode is refused.
TEST_F(BatchingTest, PlansOfWaitingEpisodesAreMadeTogether) {
  config_.plan_batch = 4;
  Start();
  service_->OnTask(TaskOf("s", "slow"));
  service_->OnObservation(Obs("s", 0));  // the plan thread waits in this plan
  while (plans_->slow.waiting() == 0) std::this_thread::yield();
  const std::vector<std::string> sources = {"p", "q", "r", "x", "t"};
  for (const std::string& s : sources) {
    service_->OnTask(TaskOf(s, s == "x" ? "broken" : "drawer-open"));
    service_->OnObservation(Obs(s, 0));
    service_->OnObservation(Obs(s, 1));
  }
  // Every plan request is queued before the plan thread is let go.
  while (service_->stats().plans_pending < 6) std::this_thread::yield();
  plans_->slow.Open();
  service_->Drain();
  // The first batch held 4 of the waiting episodes (it failed, for "x", and was made again
  // one by one), the last the remaining one.
  const std::vector<int> batches = plans_->batches();
  ASSERT_FALSE(batches.empty());
  EXPECT_EQ(batches.front(), 4);
  for (const std::string& s : sources) {
    const auto r = Of(s);
    ASSERT_EQ(r.size(), 2u) << s;
    if (s == "x") {
      EXPECT_EQ(r[0].status, Status::kPlanFailed);
      EXPECT_NE(r[0].message.find("always fails"), std::string::npos) << r[0].message;
    } else {
      EXPECT_EQ(r[0].status, Status::kOk) << s << ": " << r[0].message;
      EXPECT_EQ(r[1].status, Status::kOk) << s << ": " << r[1].message;
    }
  }
  EXPECT_EQ(service_->stats().plans, 5u);  // s, p, q, r, t
}

// A plan whose images take longer than its latents: the episode is answered as soon as the
// latents are ready, the Plan is published once its images are, and an episode that ended
// meanwhile is closed only after its Plan went out.
TEST_F(BatchingTest, PlanImagesComeLaterAndBeforeTheClose) {
  defer_images_ = true;
  Start();
  service_->OnTask(TaskOf("e"));
  for (uint32_t t = 0; t < 3; ++t) {
    msg::Observation o = Obs("e", t);
    o.last = t == 2;
    service_->OnObservation(std::move(o));
  }
  // All three are answered while the images are still being made.
  ASSERT_TRUE(WaitFor([this] { return rewards_.size() == 3; }));
  {
    std::lock_guard<std::mutex> lock(mutex_);
    EXPECT_TRUE(plans_seen_.empty());
    EXPECT_EQ(std::count(events_.begin(), events_.end(), "closed e"), 0);
    for (const msg::Reward& r : rewards_) EXPECT_EQ(r.status, Status::kOk) << r.message;
  }
  plans_->images.Open();
  service_->Drain();
  std::lock_guard<std::mutex> lock(mutex_);
  ASSERT_EQ(plans_seen_.size(), 1u);
  EXPECT_EQ(plans_seen_[0].frames.size(), 8u * 3u);
  EXPECT_EQ(plans_seen_[0].frames[0].data.size(), 64u * 64u * 3u);
  const std::vector<std::string> expected = {"reward 0", "reward 1", "reward 2", "plan",
                                             "closed e"};
  EXPECT_EQ(events_, expected);
}

// Nobody reads the Plans of "quiet": its plan's images are never made and no Plan goes out,
// while those of "viewer" are. Both episodes are answered alike and closed.
TEST_F(BatchingTest, PlanImagesAreMadeOnlyWhereThePlansAreRead) {
  defer_images_ = true;
  unread_source_ = "quiet";
  Start();
  plans_->images.Open();
  for (const std::string source : {"quiet", "viewer"}) {
    service_->OnTask(TaskOf(source));
    for (uint32_t t = 0; t < 3; ++t) {
      msg::Observation o = Obs(source, t);
      o.last = t == 2;
      service_->OnObservation(std::move(o));
    }
  }
  ASSERT_TRUE(WaitFor([this] { return rewards_.size() == 6; }));
  service_->Drain();
  const ServiceStats stats = service_->stats();
  EXPECT_EQ(stats.plans, 2u);
  EXPECT_EQ(stats.plans_unread, 1u);
  EXPECT_EQ(plans_->images_made.load(), 1);
  std::lock_guard<std::mutex> lock(mutex_);
  ASSERT_EQ(plans_seen_.size(), 1u);
  EXPECT_EQ(plans_seen_[0].source, "viewer");
  EXPECT_EQ(plans_seen_[0].frames.size(), 8u * 3u);
  for (const msg::Reward& r : rewards_) EXPECT_EQ(r.status, Status::kOk) << r.message;
  EXPECT_EQ(std::count(events_.begin(), events_.end(), "closed quiet"), 1);
  EXPECT_EQ(std::count(events_.begin(), events_.end(), "closed viewer"), 1);
}

}  // namespace
}  // namespace tevir
