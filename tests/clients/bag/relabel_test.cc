// Relabel: a recorded session replayed into a fresh server gives the same rewards.

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <thread>

#include <sys/wait.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "clients/bag/bag_file.h"
#include "clients/bag/player.h"
#include "clients/bag/recorder.h"
#include "clients/observation.h"
#include "clients/synthetic_scene.h"
#include "idl/dds.h"
#include "idl/raw_topic.h"
#include "reward_server/model/demonstration.h"
#include "tests/support/child_process.h"
#include "tests/support/heartbeat.h"

namespace tevir::bag {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

constexpr uint32_t kSteps = 16;

// The config of a test server (demo plans, no exploration term) with `extra` YAML lines.
std::string WriteConfig(const fs::path& dir, const std::string& name, const dds::DdsConfig& dds,
                        const std::string& extra = "") {
  const fs::path config = dir / (name + ".yaml");
  std::ofstream(config) << "server_id: " << name << "\ndds: {domain_id: " << dds.domain_id
                        << ", tag: " << dds.tag << "}\n"
                        << "plan_source: {kind: demo, horizon: 8, demos: {default: demo}}\n"
                        << extra;
  return config.string();
}

struct Server {
  Server(const fs::path& dir, const std::string& name, const dds::DdsConfig& dds,
         const std::string& log_name = "") {
    process = std::make_unique<testing::ChildProcess>(
        std::vector<std::string>{TEVIR_SERVER_BIN, "serve", "--config",
                                 WriteConfig(dir, name, dds)},
        (dir / ((log_name.empty() ? name : log_name) + ".log")).string());
  }
  std::unique_ptr<testing::ChildProcess> process;
};

using Key = std::pair<uint64_t, uint32_t>;  // episode, step

std::map<Key, msg::Reward> Collect(dds::Reader<msg::Reward>& reader, size_t n) {
  std::map<Key, msg::Reward> out;
  const auto deadline = std::chrono::steady_clock::now() + 30s;
  std::vector<msg::Reward> batch;
  while (out.size() < n && std::chrono::steady_clock::now() < deadline) {
    batch.clear();
    reader.Take(&batch);
    for (const auto& r : batch) out[{r.episode, r.step}] = r;
    if (batch.empty()) std::this_thread::sleep_for(2ms);
  }
  return out;
}

// A recorded live session, and the checks of a relabelled one.
class RelabelTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("tevir_relabel_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    SaveDemonstration((dir_ / "demo").string(), SyntheticScene(0).ExpertDemo(24));
  }
  void TearDown() override {
    if (!HasFailure() && getenv("TEVIR_KEEP") == nullptr) fs::remove_all(dir_);
  }

  // Records a live session: `episodes` episodes of `steps` steps, served by a server of its
  // own, each observation sent as the previous reward arrives. Returns the bag's path and fills
  // recorded_ with its rewards.
  std::string RecordSession(uint32_t domain, int episodes, uint32_t steps) {
    dds::DdsConfig live = dds::TestConfig(domain);
    live.tag += "-live-" + std::to_string(::getpid());
    Server server(dir_, "live", live);
    RecordOptions ro;
    ro.dds = live;
    ro.out = (dir_ / "session.db3").string();
    ro.report_s = 0;
    Recorder recorder(ro);
    std::thread rec([&] { recorder.Run(); });
    {
      dds::Participant p(live);
      dds::Writer<msg::Task> tasks(p, dds::kTaskTopic, dds::QosProfile::kTask);
      dds::Writer<msg::Observation> obs(p, dds::kObservationTopic, dds::QosProfile::kObservation);
      dds::Reader<msg::Reward> rewards(p, dds::kRewardTopic, dds::QosProfile::kReward);
      dds::Reader<msg::ServerStatus> status(p, dds::kServerStatusTopic, dds::QosProfile::kStatus);
      EXPECT_TRUE(obs.WaitForReaders(2, 20s)) << server.process->Log();
      EXPECT_TRUE(rewards.WaitForWriters(1, 20s));
      // The server has matched our Reward reader once a heartbeat reaches the Status reader
      // made after it (tests/support/heartbeat.h).
      EXPECT_FALSE(testing::WaitForHeartbeat(status, 20s).empty())
          << "no heartbeat from the live server";
      for (int e = 1; e <= episodes; ++e) {
        const uint64_t ep = static_cast<uint64_t>(e);
        tasks.Write(msg::Task{"worker", ep, "drawer-open", "Open a drawer.", {}, msg::NowNs()});
        const SyntheticScene scene(10 + ep);
        for (uint32_t s = 0; s < steps; ++s) {
          msg::Observation o = MakeObservation("worker", ep, s, SyntheticScene::views(),
                                               scene.Render(scene.ExpertState(s / (steps - 1.0))));
          o.last = (s + 1 == steps);
          obs.Write(o);
        }
        EXPECT_EQ(Collect(rewards, steps).size(), steps);
      }
      std::this_thread::sleep_for(300ms);  // the recorder takes the last rewards too
    }
    recorder.Stop();
    rec.join();
    recorded_ = ReadRewards(ro.out, nullptr);
    EXPECT_EQ(recorded_.size(), static_cast<size_t>(episodes) * steps);
    return ro.out;
  }

  // The Rewards of a bag by (episode, step); `counts` (if given) counts the samples per key.
  std::map<Key, msg::Reward> ReadRewards(const std::string& path, std::map<Key, int>* counts) {
    const BagReader reader(path);
    dds::Participant p(dds::TestConfig(45));
    const dds::CdrCodec codec(p, dds::TopicKind::kReward);
    std::map<Key, msg::Reward> out;
    for (const BagTopic& t : reader.topics()) {
      if (t.type != "tevir_msg::Reward") continue;
      reader.ForEach({t.id}, 0, [&](const BagMessage& m) {
        if (m.disposed) return true;
        const msg::Reward r = codec.Decode<msg::Reward>(m.data);
        EXPECT_EQ(m.source, r.source);
        out[{r.episode, r.step}] = r;
        if (counts) ++(*counts)[{r.episode, r.step}];
        return true;
      });
    }
    return out;
  }

  // Every recorded reward is in the relabelled bag once, OK and equal in every field.
  void ExpectSameRewards(const std::string& relabelled_bag) {
    std::map<Key, int> counts;
    const auto relabelled = ReadRewards(relabelled_bag, &counts);
    ASSERT_EQ(relabelled.size(), recorded_.size());
    for (const auto& [key, r] : recorded_) {
      ASSERT_EQ(counts[key], 1) << "episode " << key.first << " step " << key.second;
      const msg::Reward& n = relabelled.at(key);
      EXPECT_EQ(n.source, "worker");
      EXPECT_EQ(n.status, msg::Status::kOk) << n.message;
      EXPECT_EQ(n.total, r.total) << "episode " << key.first << " step " << key.second;
      EXPECT_EQ(n.dist, r.dist);
      EXPECT_EQ(n.prog, r.prog);
      EXPECT_EQ(n.expl, r.expl);
      EXPECT_EQ(n.h_star, r.h_star);
      EXPECT_EQ(n.m, r.m);
      EXPECT_EQ(n.obs_stamp_ns, r.obs_stamp_ns);
    }
  }

  nlohmann::json Report(const std::string& out) {
    std::ifstream in(out + "/report.json");
    return nlohmann::json::parse(in);
  }

  // Runs tevir-bag relabel to its end; returns its exit status.
  int RunRelabel(std::vector<std::string> args) {
    args.insert(args.begin(), {TEVIR_BAG_BIN, "relabel"});
    testing::ChildProcess relabel(args, (dir_ / "relabel.log").string());
    const auto status = relabel.Signal(0, 120s);
    relabel_log_ = relabel.Log();
    return status ? WEXITSTATUS(*status) : -1;
  }

  fs::path dir_;
  std::map<Key, msg::Reward> recorded_;
  std::string relabel_log_;
};

// `play --rate 0` of a session's Task and Observation samples into a fresh server gives the
// same dist, prog, h* and M (16 steps per episode stay below the server's queue limits).
TEST_F(RelabelTest, ReplayIntoFreshServerReproducesRewards) {
  const std::string bag = RecordSession(43, 2, kSteps);
  dds::DdsConfig fresh = dds::TestConfig(44);
  fresh.tag += "-fresh";
  Server server2(dir_, "fresh", fresh);
  dds::Participant p(fresh);
  dds::Reader<msg::Reward> rewards(p, dds::kRewardTopic, dds::QosProfile::kReward);
  ASSERT_TRUE(rewards.WaitForWriters(1, 20s)) << server2.process->Log();
  PlayOptions po;
  po.dds = fresh;
  po.file = bag;
  po.rate = 0;  // as fast as the server takes them
  po.topics = {"task", "observation"};
  po.wait_for_readers_s = 10;
  Player player(po);
  player.Run();
  const auto relabelled = Collect(rewards, 2 * kSteps);
  ASSERT_EQ(relabelled.size(), 2u * kSteps) << server2.process->Log();
  for (const auto& [key, r] : recorded_) {
    const msg::Reward& n = relabelled.at(key);
    ASSERT_EQ(r.status, msg::Status::kOk);
    EXPECT_EQ(n.status, msg::Status::kOk) << n.message;
    EXPECT_EQ(n.dist, r.dist) << "episode " << key.first << " step " << key.second;
    EXPECT_EQ(n.prog, r.prog);
    EXPECT_EQ(n.h_star, r.h_star);
    EXPECT_EQ(n.m, r.m);
    EXPECT_EQ(n.obs_stamp_ns, r.obs_stamp_ns);  // the replayed observation is the recorded one
  }
}

// With the same model and seeds, `tevir-bag relabel --config` reproduces every recorded
// reward exactly, with no BUSY, and writes the bag, the CSV, the curves and the report.
TEST_F(RelabelTest, ReproducesEveryRecordedReward) {
  const std::string bag = RecordSession(46, 4, kSteps);
  dds::DdsConfig fresh = dds::TestConfig(47);
  const std::string config = WriteConfig(dir_, "fresh", fresh);
  const std::string out = (dir_ / "relabelled").string();
  ASSERT_EQ(RunRelabel({bag, "--out", out, "--config", config, "--parallel", "2"}), 0)
      << relabel_log_;
  ExpectSameRewards(out + "/relabelled.db3");
  const nlohmann::json report = Report(out);
  EXPECT_EQ(report["busy_retries"], 0);
  EXPECT_EQ(report["restarts"], 0);
  EXPECT_EQ(report["new_status"], nlohmann::json({{"OK", 4 * kSteps}}));
  ASSERT_EQ(report["results"].size(), 4u);
  for (const auto& e : report["results"]) {
    EXPECT_EQ(e["attempts"], 1);
    EXPECT_EQ(e["max_abs_delta"], 0.0);
    EXPECT_DOUBLE_EQ(e["old_return"].get<double>(), e["new_return"].get<double>());
    EXPECT_TRUE(e["plan"].get<bool>());
  }
  // The new bag keeps the recording's inputs, and one new Plan per episode.
  const BagSummary s = BagReader(out + "/relabelled.db3").Summary();
  const BagSummary old = BagReader(bag).Summary();
  std::map<std::string, int64_t> counts, old_counts;
  for (const auto& t : s.topics) counts[t.topic.name] = t.count;
  for (const auto& t : old.topics) old_counts[t.topic.name] = t.count;
  EXPECT_EQ(counts.at("tevir/observation"), old_counts.at("tevir/observation"));
  EXPECT_EQ(counts.at("tevir/task"), old_counts.at("tevir/task"));
  EXPECT_EQ(counts.at("tevir/plan"), 4);
  std::ifstream csv(out + "/rewards.csv");
  int lines = 0;
  for (std::string line; std::getline(csv, line);) ++lines;
  EXPECT_EQ(lines, 1 + 4 * static_cast<int>(kSteps));
  EXPECT_TRUE(fs::exists(out + "/curves.png"));
  EXPECT_TRUE(fs::exists(out + "/report.md"));
}

// A server with a queue of one observation answers BUSY to most of a window; relabel retries
// them in order and still gets every reward, equal to the recorded one.
TEST_F(RelabelTest, SmallServerQueueLosesNothing) {
  const std::string bag = RecordSession(48, 3, kSteps);
  dds::DdsConfig fresh = dds::TestConfig(49);
  const std::string config =
      WriteConfig(dir_, "tight", fresh, "workers: 1\nlimits: {max_queue_per_worker: 1}\n");
  const std::string out = (dir_ / "relabelled").string();
  ASSERT_EQ(RunRelabel({bag, "--out", out, "--config", config, "--parallel", "3", "--window", "4"}),
            0)
      << relabel_log_;
  ExpectSameRewards(out + "/relabelled.db3");
  const nlohmann::json report = Report(out);
  EXPECT_GT(report["busy_retries"].get<int>(), 0) << "the queue limit was never reached";
  EXPECT_EQ(report["new_status"], nlohmann::json({{"OK", 3 * kSteps}}));
}

// The server is killed (SIGKILL) in the middle of a relabel with --connect and a new one is
// started: the interrupted episodes start again, and every observation still gets exactly one
// final answer, equal to the recorded one.
TEST_F(RelabelTest, ServerKillNineLosesNothing) {
  constexpr uint32_t kLong = 40;
  const std::string bag = RecordSession(50, 5, kLong);
  dds::DdsConfig target = dds::TestConfig(51);
  target.tag += "-target-" + std::to_string(::getpid());
  auto server = std::make_unique<Server>(dir_, "target", target, "target-1");
  dds::Participant p(target);
  dds::Reader<msg::Reward> watch(p, dds::kRewardTopic, dds::QosProfile::kReward);
  const std::string out = (dir_ / "relabelled").string();
  std::vector<std::string> args = {
      TEVIR_BAG_BIN, "relabel",   bag,          "--out",
      out,           "--connect", "--domain",   std::to_string(target.domain_id),
      "--tag",       target.tag,  "--parallel", "1",
      "--window",    "1",         "--timeout",  "2"};
  testing::ChildProcess relabel(args, (dir_ / "relabel.log").string());
  // Kill the server once the relabel is under way.
  size_t seen = 0;
  const auto deadline = std::chrono::steady_clock::now() + 30s;
  std::vector<msg::Reward> batch;
  while (seen < 20 && std::chrono::steady_clock::now() < deadline) {
    batch.clear();
    watch.Take(&batch);
    seen += batch.size();
    if (batch.empty()) std::this_thread::sleep_for(1ms);
  }
  ASSERT_GE(seen, 20u) << relabel.Log();
  server->process->Signal(SIGKILL, 5s);
  std::this_thread::sleep_for(500ms);
  server = std::make_unique<Server>(dir_, "target", target, "target-2");
  const auto status = relabel.Signal(0, 120s);
  ASSERT_TRUE(status.has_value()) << relabel.Log();
  ASSERT_EQ(WEXITSTATUS(*status), 0) << relabel.Log();
  ExpectSameRewards(out + "/relabelled.db3");
  const nlohmann::json report = Report(out);
  EXPECT_GE(report["restarts"].get<int>(), 1) << "the kill did not interrupt an episode";
  EXPECT_EQ(report["new_status"], nlohmann::json({{"OK", 5 * kLong}}));
}

}  // namespace
}  // namespace tevir::bag
