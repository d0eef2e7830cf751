// RewardClient against a running tevir-server (the real process, demo plans): rewards by
// future and callback, the plan, the server's error statuses as typed errors, timeouts, and
// two clients at once.

#include <unistd.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <future>
#include <thread>

#include <gtest/gtest.h>

#include "base/check.h"
#include "clients/observation.h"
#include "clients/reward_client.h"
#include "clients/synthetic_scene.h"
#include "idl/dds.h"
#include "reward_server/model/demonstration.h"
#include "tests/support/child_process.h"

namespace tevir::clients {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

constexpr uint32_t kDomain = 41;
constexpr int kSteps = 12;

msg::Observation Frame(const std::string& source, uint64_t episode, uint32_t step) {
  const SyntheticScene scene(3);
  return MakeObservation(source, episode, step, SyntheticScene::views(),
                         scene.Render(scene.ExpertState(static_cast<double>(step) / (kSteps - 1))));
}

// Each future's Reward is OK, for steps first_step, first_step + 1, ... in order.
void ExpectOkInOrder(std::vector<std::future<msg::Reward>>& waiting, uint32_t first_step) {
  for (uint32_t i = 0; i < waiting.size(); ++i) {
    const msg::Reward r = waiting[i].get();
    EXPECT_EQ(r.status, msg::Status::kOk) << r.message;
    EXPECT_EQ(r.step, first_step + i);
  }
}

class RewardClientTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("tevir_rc_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    SaveDemonstration((dir_ / "demo").string(), SyntheticScene(0).ExpertDemo(kSteps));
    dds_ = dds::TestConfig(kDomain);
    dds_.tag = "tevir-rc-" + std::to_string(::getpid());
    std::ofstream(dir_ / "server.yaml")
        << "server_id: rc-server\n"
        << "dds: {domain_id: " << kDomain << ", tag: " << dds_.tag << "}\n"
        << "plan_source: {kind: demo, horizon: 8, demos: {default: demo}}\n"
        << "limits: {task_wait_s: 0.5}\n"
        << "heartbeat_s: 0.2\n";
    server_ = std::make_unique<testing::ChildProcess>(
        std::vector<std::string>{TEVIR_SERVER_BIN, "serve", "--config",
                                 (dir_ / "server.yaml").string()},
        (dir_ / "server.log").string());
    participant_ = std::make_unique<dds::Participant>(dds_);
  }

  void TearDown() override {
    participant_.reset();
    server_.reset();
    fs::remove_all(dir_);
  }

  // A new server on the same config (the old one killed first), logging to server2.log.
  void RestartServer() {
    server_ = std::make_unique<testing::ChildProcess>(
        std::vector<std::string>{TEVIR_SERVER_BIN, "serve", "--config",
                                 (dir_ / "server.yaml").string()},
        (dir_ / "server2.log").string());
  }

  // Expect(obs) with its outcome as a future.
  static std::future<msg::Reward> Watch(RewardClient& client, const msg::Observation& obs,
                                        std::chrono::milliseconds timeout) {
    auto promise = std::make_shared<std::promise<msg::Reward>>();
    client.Expect(obs, timeout, [promise](const RewardResult& r) {
      if (r.reward) {
        promise->set_value(*r.reward);
      } else {
        promise->set_exception(r.error);
      }
    });
    return promise->get_future();
  }

  dds::DdsConfig dds_;
  fs::path dir_;
  std::unique_ptr<testing::ChildProcess> server_;
  std::unique_ptr<dds::Participant> participant_;
};

TEST_F(RewardClientTest, ScoresAnEpisodeByFutureAndCallbackAndReadsThePlan) {
  RewardClient client(*participant_, "cell-a", /*first_episode=*/1, {}, RewardClient::Plans::kRead);
  const msg::ServerStatus status = client.WaitForServer(20s);
  EXPECT_EQ(status.server_id, "rc-server");
  ASSERT_TRUE(client.LatestServerStatus().has_value());

  const uint64_t episode = client.StartEpisode({"drawer-open", "Open a drawer.", {}});
  EXPECT_EQ(episode, 1u);
  std::vector<std::future<msg::Reward>> futures;
  for (uint32_t t = 0; t + 1 < kSteps; ++t)
    futures.push_back(client.Send(Frame("cell-a", 1, t), 10s));
  std::promise<RewardResult> last;
  msg::Observation final_obs = Frame("cell-a", 1, kSteps - 1);
  final_obs.last = true;
  client.Send(final_obs, 10s, [&last](const RewardResult& r) { last.set_value(r); });

  double previous_m = 0;
  for (uint32_t t = 0; t + 1 < kSteps; ++t) {
    const msg::Reward r = futures[t].get();
    EXPECT_EQ(r.step, t);
    EXPECT_EQ(r.source, "cell-a");
    EXPECT_GT(r.total, 0.0);
    EXPECT_GE(r.m, previous_m);  // the progress pointer never moves back
    previous_m = r.m;
  }
  const RewardResult final_result = last.get_future().get();
  ASSERT_TRUE(final_result.reward.has_value());
  EXPECT_EQ(final_result.get().step, static_cast<uint32_t>(kSteps - 1));
  EXPECT_GT(final_result.get().m, 1u);  // the expert moved through the plan

  const msg::Plan plan = client.WaitForPlan("cell-a", 1, 10s);
  EXPECT_EQ(plan.horizon, 8u);
  EXPECT_EQ(plan.frames.size(), 8u * 3u);
  client.EndEpisode(episode);
}

TEST_F(RewardClientTest, ServerErrorsArriveAsTypedErrors) {
  RewardClient client(*participant_, "cell-b");
  client.WaitForServer(20s);
  const uint64_t episode = client.StartEpisode({"drawer-open", "Open a drawer.", {}});

  msg::Observation bad = Frame("cell-b", episode, 0);
  bad.views[0].width = 32;  // the bytes are for 64×64
  std::future<msg::Reward> bad_image = client.Send(bad, 10s);
  std::future<msg::Reward> good = client.Send(Frame("cell-b", episode, 1), 10s);
  std::future<msg::Reward> repeated = client.Send(Frame("cell-b", episode, 1), 10s);
  msg::Observation missing = Frame("cell-b", episode, 2);
  missing.views.pop_back();
  std::future<msg::Reward> missing_view = client.Send(missing, 10s);

  auto status_of = [](std::future<msg::Reward>& f) {
    try {
      f.get();
    } catch (const StatusError& e) {
      EXPECT_FALSE(e.peer_message().empty());
      return e.status();
    }
    return msg::Status::kOk;
  };
  EXPECT_EQ(status_of(bad_image), msg::Status::kBadImage);
  EXPECT_EQ(status_of(good), msg::Status::kOk);
  EXPECT_EQ(status_of(repeated), msg::Status::kStepOutOfOrder);
  EXPECT_EQ(status_of(missing_view), msg::Status::kMissingView);

  // An observation of an episode whose Task never came: UNKNOWN_EPISODE after task_wait_s.
  std::future<msg::Reward> unknown = client.Send(Frame("cell-b", 99, 0), 10s);
  EXPECT_EQ(status_of(unknown), msg::Status::kUnknownEpisode);
  // The error text names the step and the status.
  bad.step = 10;
  try {
    client.Score(bad, 10s);
    FAIL() << "a bad image was scored";
  } catch (const StatusError& e) {
    EXPECT_NE(std::string(e.what()).find("BAD_IMAGE"), std::string::npos) << e.what();
  }
  // A client made without Plans::kRead does not read Plans, and says so when asked for one.
  EXPECT_THROW(client.WaitForPlan("cell-b", episode, 100ms), InvalidArgument);
}

TEST_F(RewardClientTest, RewardsThatArriveBeforeExpectAreKept) {
  RewardClient watcher(*participant_, "watcher");
  watcher.WaitForServer(20s);
  // Another peer publishes the Task and the Observation; the watcher asks afterwards.
  dds::Writer<msg::Task> tasks(*participant_, dds::kTaskTopic, dds::QosProfile::kTask);
  dds::Writer<msg::Observation> obs(*participant_, dds::kObservationTopic,
                                    dds::QosProfile::kObservation);
  ASSERT_TRUE(obs.WaitForReaders(1, 10s));
  msg::Task task;
  task.source = "robot";
  task.episode = 5;
  task.task_name = "drawer-open";
  task.text = "Open a drawer.";
  tasks.Write(task);
  obs.Write(Frame("robot", 5, 0));
  std::this_thread::sleep_for(1500ms);  // the Reward has come and gone by now
  const msg::Reward r = watcher.Expect("robot", 5, 0, 5s).get();
  EXPECT_EQ(r.status, msg::Status::kOk);
  EXPECT_EQ(r.source, "robot");
}

TEST_F(RewardClientTest, TwoClientsAtOnceGetOnlyTheirOwnRewards) {
  auto run = [&](const std::string& source, std::vector<msg::Reward>* out) {
    RewardClient client(*participant_, source);
    client.WaitForServer(20s);
    const uint64_t episode = client.StartEpisode({"drawer-open", "Open a drawer.", {}});
    std::vector<std::future<msg::Reward>> futures;
    for (uint32_t t = 0; t < kSteps; ++t)
      futures.push_back(client.Send(Frame(source, episode, t), 15s));
    for (auto& f : futures) out->push_back(f.get());
  };
  std::vector<msg::Reward> a, b;
  std::thread ta([&] { run("worker-a", &a); });
  std::thread tb([&] { run("worker-b", &b); });
  ta.join();
  tb.join();
  ASSERT_EQ(a.size(), static_cast<size_t>(kSteps));
  ASSERT_EQ(b.size(), static_cast<size_t>(kSteps));
  for (uint32_t t = 0; t < kSteps; ++t) {
    EXPECT_EQ(a[t].source, "worker-a");
    EXPECT_EQ(b[t].source, "worker-b");
    EXPECT_EQ(a[t].step, t);
    EXPECT_EQ(b[t].step, t);
    EXPECT_EQ(a[t].status, msg::Status::kOk);
    EXPECT_EQ(b[t].status, msg::Status::kOk);
  }
}

TEST_F(RewardClientTest, ARestartedClientDoesNotReuseAnEndedEpisode) {
  uint64_t first = 0;
  {
    RewardClient client(*participant_, "cell-r");
    client.WaitForServer(20s);
    first = client.StartEpisode({"drawer-open", "Open a drawer.", {}});
    msg::Observation o = Frame("cell-r", first, 0);
    o.last = true;  // the server forgets the episode, and remembers that it ended
    EXPECT_EQ(client.Score(o, 10s).status, msg::Status::kOk);
  }
  RewardClient again(*participant_, "cell-r");  // the same source, after a restart
  again.WaitForServer(20s);
  const uint64_t second = again.StartEpisode({"drawer-open", "Open a drawer.", {}});
  EXPECT_GT(second, first);
  EXPECT_EQ(again.Score(Frame("cell-r", second, 0), 10s).status, msg::Status::kOk);
  // The ended key itself is refused, as the server promises.
  try {
    again.Score(Frame("cell-r", first, 1), 10s);
    FAIL() << "an ended episode was scored";
  } catch (const StatusError& e) {
    EXPECT_EQ(e.status(), msg::Status::kEpisodeEnded);
  }
}

TEST_F(RewardClientTest, UnansweredObservationsAreSentAgainToARestartedServer) {
  RewardClient client(*participant_, "cell-k");
  client.WaitForServer(20s);
  const uint64_t ep = client.StartEpisode({"drawer-open", "Open a drawer.", {}});
  for (uint32_t s = 0; s < 3; ++s)
    EXPECT_EQ(client.Score(Frame("cell-k", ep, s), 10s).status, msg::Status::kOk);
  // kill -9: the observations sent now reach no server.
  ASSERT_TRUE(server_->Signal(SIGKILL, 5s).has_value());
  std::vector<std::future<msg::Reward>> waiting;
  for (uint32_t s = 3; s < 6; ++s) waiting.push_back(client.Send(Frame("cell-k", ep, s), 30s));
  std::this_thread::sleep_for(500ms);
  RestartServer();
  // The new server (same id, later start) gets them again from the client, and the durable Task:
  // each is answered once, in order.
  ExpectOkInOrder(waiting, 3);
  EXPECT_EQ(client.Score(Frame("cell-k", ep, 6), 10s).status, msg::Status::kOk);
}

// The sim bridge's path: another peer publishes the Task and the Observations, and a worker
// watches them with Expect(obs). Those unanswered at a kill -9 are sent again by the watcher.
TEST_F(RewardClientTest, WatchedObservationsOfAnotherPeerAreSentAgainToARestartedServer) {
  RewardClient publisher(*participant_, "bridge-k");  // stands in for the sim bridge
  RewardClient watcher(*participant_, "bridge-k");
  watcher.WaitForServer(20s);
  const uint64_t ep = publisher.StartEpisode({"drawer-open", "Open a drawer.", {}});
  EXPECT_EQ(publisher.Score(Frame("bridge-k", ep, 0), 10s).status, msg::Status::kOk);
  ASSERT_TRUE(server_->Signal(SIGKILL, 5s).has_value());
  dds::Writer<msg::Observation> bridge(*participant_, dds::kObservationTopic,
                                       dds::QosProfile::kObservation);
  std::vector<std::future<msg::Reward>> waiting;
  for (uint32_t s = 1; s < 4; ++s) {
    const msg::Observation obs = Frame("bridge-k", ep, s);
    bridge.Write(obs);  // reaches no server
    waiting.push_back(Watch(watcher, obs, 30s));
  }
  std::this_thread::sleep_for(500ms);
  RestartServer();
  ExpectOkInOrder(waiting, 1);
}

// A watched observation the server never had (its publisher died before a lost packet was
// repeated; the soak met it) is sent again after the resend delay, and answered once.
TEST_F(RewardClientTest, AWatchedObservationTheServerNeverHadIsSentAgainAfterTheDelay) {
  RewardClient publisher(*participant_, "lost-k");
  RewardClient watcher(*participant_, "lost-k");
  watcher.SetResendAfter(1s);
  watcher.WaitForServer(20s);
  const uint64_t ep = publisher.StartEpisode({"drawer-open", "Open a drawer.", {}});
  EXPECT_EQ(publisher.Score(Frame("lost-k", ep, 0), 10s).status, msg::Status::kOk);
  // Step 1 is watched but never published: only the watcher's copy can reach the server.
  const auto start = std::chrono::steady_clock::now();
  std::future<msg::Reward> answer = Watch(watcher, Frame("lost-k", ep, 1), 20s);
  const msg::Reward r = answer.get();
  EXPECT_EQ(r.status, msg::Status::kOk) << r.message;
  EXPECT_GE(std::chrono::steady_clock::now() - start, 900ms) << "sent before the delay";
  EXPECT_THROW(watcher.SetResendAfter(0ms), std::exception);
}

TEST_F(RewardClientTest, ACallbackThatThrowsDoesNotStopTheClient) {
  RewardClient client(*participant_, "cell-t");
  client.WaitForServer(20s);
  const uint64_t episode = client.StartEpisode({"drawer-open", "Open a drawer.", {}});
  std::promise<void> thrown;
  client.Send(Frame("cell-t", episode, 0), 10s, [&thrown](const RewardResult&) {
    thrown.set_value();
    throw std::runtime_error("a careless callback");
  });
  thrown.get_future().get();
  EXPECT_EQ(client.Score(Frame("cell-t", episode, 1), 10s).status, msg::Status::kOk);
}

TEST(RewardClientNoServerTest, TimesOutWithTypedErrors) {
  dds::DdsConfig config = dds::TestConfig(42);
  config.tag = "tevir-rc-none-" + std::to_string(::getpid());
  const dds::Participant participant(config);
  RewardClient client(participant, "lonely", 0, {}, RewardClient::Plans::kRead);
  const auto start = std::chrono::steady_clock::now();
  EXPECT_THROW(client.WaitForServer(300ms), TimeoutError);
  EXPECT_FALSE(client.LatestServerStatus().has_value());
  const uint64_t episode = client.StartEpisode({"drawer-open", "Open a drawer.", {}});
  std::future<msg::Reward> f = client.Send(Frame("lonely", episode, 0), 300ms);
  ASSERT_EQ(f.wait_for(5s), std::future_status::ready);  // completed by the client, not left
  EXPECT_THROW(f.get(), TimeoutError);
  EXPECT_THROW(client.WaitForPlan("lonely", episode, 100ms), TimeoutError);
  EXPECT_LT(std::chrono::steady_clock::now() - start, 5s);
  // Bad requests are refused before anything is sent.
  EXPECT_THROW(client.StartEpisode({"", "Open a drawer.", {}}), std::exception);
  EXPECT_THROW(client.Send(Frame("someone-else", 1, 0), 100ms), std::exception);
}

TEST(RewardClientNoServerTest, PendingRequestsEndWhenTheClientGoes) {
  dds::DdsConfig config = dds::TestConfig(42);
  config.tag = "tevir-rc-gone-" + std::to_string(::getpid());
  const dds::Participant participant(config);
  std::future<msg::Reward> f;
  {
    RewardClient client(participant, "short-lived");
    f = client.Send(Frame("short-lived", 1, 0), 60s);
  }
  ASSERT_EQ(f.wait_for(0s), std::future_status::ready);
  EXPECT_THROW(f.get(), TimeoutError);
}

}  // namespace
}  // namespace tevir::clients
