// Hostile input over DDS (issue 15): the bytes a hostile or broken client sent to a real
// tevir-server, each answered with a clear status and none costing the server time, memory or
// log space out of proportion.

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "clients/observation.h"
#include "clients/synthetic_scene.h"
#include "idl/dds.h"
#include "reward_server/model/demonstration.h"
#include "reward_server/model/rgb_image.h"
#include "tests/support/child_process.h"
#include "tests/support/heartbeat.h"

namespace tevir {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using msg::Status;

constexpr uint32_t kDomain = 23;
constexpr int kMaxEpisodes = 2;
#if defined(__SANITIZE_ADDRESS__)
constexpr bool kAddressSanitizer = true;
#else
constexpr bool kAddressSanitizer = false;
#endif

msg::Observation Frame(const std::string& source, uint64_t episode, uint32_t step) {
  const SyntheticScene scene(3);
  return MakeObservation(source, episode, step, SyntheticScene::views(),
                         scene.Render(scene.ExpertState(step / 10.0)));
}

class HostileInputTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("tevir_hostile_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    SaveDemonstration((dir_ / "demo").string(), SyntheticScene(0).ExpertDemo(12));
    dds_ = dds::TestConfig(kDomain);
    std::ofstream(dir_ / "server.yaml")
        << "server_id: hostile\ndds: {domain_id: " << kDomain << ", tag: " << dds_.tag << "}\n"
        << "plan_source: {kind: demo, horizon: 8, demos: {default: demo}}\n"
        << "limits: {task_wait_s: 5.0, max_episodes: " << kMaxEpisodes << "}\n"
        << "log_level: info\nheartbeat_s: 0.2\n";
    // AddressSanitizer holds freed memory in a quarantine (256 MB by default), so the server's
    // RSS would measure the quarantine, not what it keeps: the memory test's server frees at
    // once (use-after-free is still caught in every other test).
    const bool memory_test =
        std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) ==
        "EndedEpisodesKeepOnlyTheirKeys";
    const char* asan = std::getenv("ASAN_OPTIONS");
    const std::string asan_before = asan != nullptr ? asan : "";
    if (kAddressSanitizer && memory_test) {
      ::setenv("ASAN_OPTIONS", (asan_before + ":quarantine_size_mb=0").c_str(), 1);
    }
    server_ = std::make_unique<testing::ChildProcess>(
        std::vector<std::string>{TEVIR_SERVER_BIN, "serve", "--config",
                                 (dir_ / "server.yaml").string()},
        (dir_ / "server.log").string());
    if (kAddressSanitizer && memory_test) {
      if (asan != nullptr) {
        ::setenv("ASAN_OPTIONS", asan_before.c_str(), 1);
      } else {
        ::unsetenv("ASAN_OPTIONS");
      }
    }
    participant_ = std::make_unique<dds::Participant>(dds_);
    tasks_ = std::make_unique<dds::Writer<msg::Task>>(*participant_, dds::kTaskTopic,
                                                      dds::QosProfile::kTask);
    obs_ = std::make_unique<dds::Writer<msg::Observation>>(*participant_, dds::kObservationTopic,
                                                           dds::QosProfile::kObservation);
    rewards_ = std::make_unique<dds::Reader<msg::Reward>>(*participant_, dds::kRewardTopic,
                                                          dds::QosProfile::kReward);
    ASSERT_TRUE(obs_->WaitForReaders(1, 20s)) << server_->Log();
    ASSERT_TRUE(rewards_->WaitForWriters(1, 20s)) << server_->Log();
    // The server has matched our Reward reader once a heartbeat reaches a Status reader made
    // after it (tests/support/heartbeat.h).
    dds::Reader<msg::ServerStatus> status(*participant_, dds::kServerStatusTopic,
                                          dds::QosProfile::kStatus);
    ASSERT_FALSE(testing::WaitForHeartbeat(status, 20s).empty()) << "no heartbeat from the server\n"
                                                                 << server_->Log();
  }
  void TearDown() override {
    rewards_.reset(), obs_.reset(), tasks_.reset(), participant_.reset();
    server_.reset();
    if (!HasFailure()) fs::remove_all(dir_);
  }

  msg::Task Task(const std::string& source, uint64_t episode) const {
    return msg::Task{source, episode, "drawer-open", "Open a drawer.", {}, msg::NowNs()};
  }

  // The reward of (source, episode, step), and how long it took from now.
  std::pair<msg::Reward, double> Answer(const msg::Observation& o) {
    const auto start = std::chrono::steady_clock::now();
    obs_->Write(o);
    const auto deadline = start + 20s;
    std::vector<msg::Reward> batch;
    while (std::chrono::steady_clock::now() < deadline) {
      batch.clear();
      rewards_->Take(&batch);
      for (const msg::Reward& r : batch) {
        if (r.source == o.source && r.episode == o.episode && r.step == o.step) {
          return {r,
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count()};
        }
      }
      if (batch.empty()) std::this_thread::sleep_for(2ms);
    }
    ADD_FAILURE() << "no answer for " << o.source.substr(0, 40) << "#" << o.episode << " step "
                  << o.step << "\n"
                  << server_->Log();
    return {msg::Reward{}, 20.0};
  }

  fs::path dir_;
  dds::DdsConfig dds_;
  std::unique_ptr<testing::ChildProcess> server_;
  std::unique_ptr<dds::Participant> participant_;
  std::unique_ptr<dds::Writer<msg::Task>> tasks_;
  std::unique_ptr<dds::Writer<msg::Observation>> obs_;
  std::unique_ptr<dds::Reader<msg::Reward>> rewards_;
};

// A PNG or JPEG whose header declares 12000x12000 is refused from its header, never decoded
// (a real 140 KB PNG of that size took 1.3 GB and seconds of a worker).
TEST_F(HostileInputTest, ImageBombsAreRefusedFromTheirHeader) {
  tasks_->Write(Task("bomb", 1));
  msg::Observation o = Frame("bomb", 1, 0);
  RgbImage im(64, 64);
  im.pixels = o.views[0].data;
  std::vector<uint8_t> png = EncodePng(im);
  for (int i : {16, 20}) {  // IHDR width and height, big-endian: 12000
    png[i] = 0, png[i + 1] = 0, png[i + 2] = 0x2e, png[i + 3] = 0xe0;
  }
  o.views[0].encoding = msg::Encoding::kPng;
  o.views[0].data = png;
  auto [r, seconds] = Answer(o);
  EXPECT_EQ(r.status, Status::kBadImage);
  EXPECT_NE(r.message.find("header says 12000x12000"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("not decoded"), std::string::npos) << r.message;
  EXPECT_LT(seconds, 2.0);
  // A JPEG's frame header the same way (SOF0 height and width).
  std::vector<uint8_t> jpeg = {0xff, 0xd8, 0xff, 0xc0, 0x00, 0x11, 0x08, 0x2e, 0xe0, 0x2e, 0xe0};
  jpeg.resize(200, 0);
  o = Frame("bomb", 1, 1);
  o.views[1].encoding = msg::Encoding::kJpeg;
  o.views[1].data = jpeg;
  r = Answer(o).first;
  EXPECT_EQ(r.status, Status::kBadImage);
  EXPECT_NE(r.message.find("header says 12000x12000"), std::string::npos) << r.message;
  // rgb8 declared 4e9 x 4e9: the message says so (no 64-bit overflow), and the episode goes on.
  o = Frame("bomb", 1, 2);
  o.views[2].width = 4000000000u, o.views[2].height = 4000000000u;
  r = Answer(o).first;
  EXPECT_EQ(r.status, Status::kBadImage);
  EXPECT_NE(r.message.find("4000000000x4000000000"), std::string::npos) << r.message;
  EXPECT_EQ(Answer(Frame("bomb", 1, 3)).first.status, Status::kOk);
}

// Finite but huge overrides are BAD_VALUE: an OK reward is always finite.
TEST_F(HostileInputTest, HugeOverridesAreBadValue) {
  msg::Task t = Task("huge", 1);
  t.overrides.has_alpha = true, t.overrides.alpha = 1e308;
  tasks_->Write(t);
  t = Task("huge", 2);
  t.overrides.has_beta = true, t.overrides.beta = 1e308;
  tasks_->Write(t);
  t = Task("huge", 3);
  t.overrides.weights = {{"left", 1e308}};
  tasks_->Write(t);
  for (uint64_t e = 1; e <= 3; ++e) {
    msg::Observation o = Frame("huge", e, 0);
    o.last = true;  // ends the episode: the table holds max_episodes = 2
    const msg::Reward r = Answer(o).first;
    EXPECT_EQ(r.status, Status::kBadValue) << "episode " << e << ": " << r.message;
    EXPECT_NE(r.message.find(e == 1   ? "alpha"
                             : e == 2 ? "beta"
                                      : "weight"),
              std::string::npos)
        << r.message;
  }
}

// A 1 MiB instruction and a 200 KiB source are TOO_LARGE, and the log stays short.
TEST_F(HostileInputTest, BigStringsAreTooLargeAndLogsAreCut) {
  msg::Task t = Task("big-text", 1);
  t.text.assign(1 << 20, 'x');
  tasks_->Write(t);
  msg::Reward r = Answer(Frame("big-text", 1, 0)).first;
  EXPECT_EQ(r.status, Status::kTooLarge) << r.message;
  EXPECT_NE(r.message.find("text 1048576 bytes"), std::string::npos) << r.message;

  const std::string big_source(200 << 10, 's');
  tasks_->Write(Task(big_source, 1));
  r = Answer(Frame(big_source, 1, 0)).first;
  EXPECT_EQ(r.status, Status::kTooLarge) << r.message.substr(0, 200);
  EXPECT_EQ(r.source, big_source);  // answered to its own key
  EXPECT_EQ(Answer(Frame(big_source, 1, 1)).first.status, Status::kTooLarge);

  // An unknown task name is said once in the log.
  t = Task("unknown", 1);
  t.task_name = "no-such-task";
  tasks_->Write(t);
  EXPECT_EQ(Answer(Frame("unknown", 1, 0)).first.status, Status::kOk);

  std::this_thread::sleep_for(300ms);
  const std::string log = server_->Log();
  size_t longest = 0, start = 0;
  while (start < log.size()) {
    size_t end = log.find('\n', start);
    if (end == std::string::npos) end = log.size();
    longest = std::max(longest, end - start);
    start = end + 1;
  }
  EXPECT_LT(longest, 1000u) << "a log line of " << longest << " bytes";
  EXPECT_LT(log.size(), 200000u);
  EXPECT_NE(log.find("'no-such-task' is not in the config"), std::string::npos) << log;
}

// A Task refused because the episode table is full is remembered: its observations are BUSY
// with the reason, at once, not UNKNOWN_EPISODE after task_wait_s.
TEST_F(HostileInputTest, AFullTableAnswersBusyWithItsReason) {
  // Task-only episodes may reach 4 x max_episodes (a restarted server gets every live Task).
  const int flood = 4 * kMaxEpisodes + 6;
  for (int e = 1; e <= flood; ++e) tasks_->Write(Task("flood", static_cast<uint64_t>(e)));
  std::this_thread::sleep_for(500ms);
  auto [r, seconds] = Answer(Frame("flood", static_cast<uint64_t>(flood), 0));
  EXPECT_EQ(r.status, Status::kBusy) << r.message;
  EXPECT_NE(r.message.find("Task was refused"), std::string::npos) << r.message;
  EXPECT_LT(seconds, 2.0) << "answered after task_wait_s, not at once";
  // An accepted one is served.
  EXPECT_EQ(Answer(Frame("flood", 1, 0)).first.status, Status::kOk);
}

// The server's resident memory (MB), from /proc.
double RssMb(pid_t pid) {
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  }
  return 0.0;
}

// Ended episodes keep only their keys: episodes with the longest text allowed, each planned
// (8 frames x 3 views, 288 KiB) and ended, leave the server's memory flat. Kept whole, 160 of
// them would hold 46 MB of plans alone.
TEST_F(HostileInputTest, EndedEpisodesKeepOnlyTheirKeys) {
  const auto run_episodes = [&](int from, int to) {
    for (int e = from; e < to; ++e) {
      msg::Task t = Task("ended-" + std::to_string(e), 1);
      t.text.assign(4000, 't');
      tasks_->Write(t);
      msg::Observation o = Frame(t.source, 1, 0);
      o.last = true;  // ends the episode
      ASSERT_EQ(Answer(o).first.status, Status::kOk);
      tasks_->Dispose(t);
    }
  };
  run_episodes(0, 40);  // warm: allocator pools, DDS history, the plan cache
  const double before = RssMb(server_->pid());
  run_episodes(40, 200);
  const double after = RssMb(server_->pid());
  ASSERT_GT(before, 0.0);
  std::printf("server RSS after 40 episodes %.1f MB, after 200 %.1f MB\n", before, after);
  EXPECT_LT(after - before, 15.0) << "RSS " << before << " MB -> " << after << " MB";
  // Each ended episode is still known: a late observation is EPISODE_ENDED, not a new episode.
  EXPECT_EQ(Answer(Frame("ended-7", 1, 1)).first.status, Status::kEpisodeEnded);
}

}  // namespace
}  // namespace tevir
