// tevir-load against a tevir-server of its own process: every step answered once, the figures
// it promises, BUSY counted when the server's queues are full, and `tevir-server status`.

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "base/check.h"
#include "clients/client_errors.h"
#include "clients/load/load_generator.h"
#include "idl/dds.h"
#include "tests/support/child_process.h"
#include "tests/support/run_command.h"

namespace tevir::clients {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

using testing::RunCommand;
using Result = testing::CommandResult;

// The shipped config with `limits_yaml` lines added under limits:, its bundle made absolute.
std::string WriteConfig(const fs::path& dir, const std::string& limits_yaml) {
  std::ifstream in(std::string(TEVIR_SOURCE_DIR) + "/reward_server/config/default.yaml");
  std::stringstream text;
  text << in.rdbuf();
  std::string s = text.str();
  const std::string bundle = "bundle: ../../models/default";
  const size_t at = s.find(bundle);
  TEVIR_DEMAND(at != std::string::npos);
  s.replace(at, bundle.size(), "bundle: " + std::string(TEVIR_SOURCE_DIR) + "/models/default");
  const size_t limits = s.find("limits:\n");
  TEVIR_DEMAND(limits != std::string::npos);
  s.insert(limits + 8, limits_yaml);
  const std::string path = (dir / "server.yaml").string();
  std::ofstream(path) << s;
  return path;
}

class LoadTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("tevir_load_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
    dds_ = dds::TestConfig(static_cast<uint32_t>(120 + ::getpid() % 40));
  }
  void TearDown() override {
    server_.reset();
    if (!HasFailure()) fs::remove_all(dir_);
  }
  void StartServer(const std::string& config) {
    server_ = std::make_unique<testing::ChildProcess>(
        std::vector<std::string>{TEVIR_SERVER_BIN, "serve", "--config", config, "--domain",
                                 std::to_string(dds_.domain_id), "--tag", dds_.tag, "--log-level",
                                 "warn"},
        (dir_ / "server.log").string());
  }
  // Options for an in-process load of `workers` workers, without the progress line.
  static LoadOptions Options(int workers, double seconds, int episode_steps) {
    LoadOptions o;
    o.workers = workers;
    o.seconds = seconds;
    o.episode_steps = episode_steps;
    o.progress = false;
    return o;
  }
  std::string DdsArgs() const {
    return " --domain " + std::to_string(dds_.domain_id) + " --tag " + dds_.tag;
  }

  fs::path dir_;
  dds::DdsConfig dds_;
  std::unique_ptr<testing::ChildProcess> server_;
};

// The command line, lockstep, PNG views, reading the Plans: every step sent is answered OK once,
// each worker's first step waits for its plan, and the server's CPU and memory come from its
// heartbeat.
TEST_F(LoadTest, LockstepPngAnswersEveryStepOnceWithTheServersCost) {
  StartServer(std::string(TEVIR_SOURCE_DIR) + "/reward_server/config/default.yaml");
  const Result r =
      RunCommand(std::string(TEVIR_LOAD_BIN) + DdsArgs() +
                 " --workers 2 --seconds 1 --steps 8 --encoding png --read-plans --json --out " +
                 (dir_ / "load.json").string() + " 2>&1");
  ASSERT_EQ(r.exit_code, 0) << r.out << server_->Log();
  const json f = json::parse(r.out.substr(r.out.find('{')));
  EXPECT_EQ(json::parse(std::ifstream(dir_ / "load.json")), f);
  EXPECT_EQ(f["mode"], "lockstep");
  EXPECT_EQ(f["encoding"], "png");
  EXPECT_GE(f["episodes"].get<int64_t>(), 2);
  EXPECT_GE(f["steps"].get<int64_t>(), 16);
  EXPECT_EQ(f["steps"], f["sent"]) << f.dump(2);
  EXPECT_EQ(f["lost"], 0);
  EXPECT_EQ(f["unmatched"], 0);
  EXPECT_EQ(f["busy"], 0);
  EXPECT_TRUE(f["errors"].empty()) << f.dump(2);
  EXPECT_EQ(f["read_plans"], true);
  EXPECT_GE(f["plans"].get<int64_t>(), 2);
  for (const char* key :
       {"steps_per_s", "p50_ms", "p99_ms", "p999_ms", "first_step_p50_ms", "plan_ms"}) {
    EXPECT_GT(f[key].get<double>(), 0.0) << key;
  }
  // The first step waits for the plan, the others do not.
  EXPECT_GT(f["first_step_p50_ms"].get<double>(), f["p50_ms"].get<double>());
  EXPECT_GE(f["p999_ms"].get<double>(), f["p99_ms"].get<double>());
  EXPECT_GT(f["server"]["cpu_cores"].get<double>(), 0.0) << f.dump(2);
  EXPECT_GT(f["server"]["rss_mb"].get<double>(), 50.0) << f.dump(2);
  EXPECT_EQ(f["server"]["server_id"], "tevir-default");
  EXPECT_GT(f["load_cpu_cores"].get<double>(), 0.0);
}

// Open loop at a set rate: steps go out on schedule without waiting, JPEG views; every one is
// answered.
TEST_F(LoadTest, OpenLoopSendsOnScheduleAndEveryStepIsAnswered) {
  StartServer(std::string(TEVIR_SOURCE_DIR) + "/reward_server/config/default.yaml");
  dds::Participant participant(dds_);
  LoadOptions o = Options(2, 1.0, 10);
  o.encoding = "jpeg";
  o.rate_hz = 20.0;
  const json f = RunLoad(participant, o);
  std::printf("%s\n", LoadSummary(f).c_str());
  EXPECT_EQ(f["mode"], "open-loop");
  // 20 Hz for 1 s, and each worker finishes its first 10-step episode: 20 to 22 per worker.
  EXPECT_GE(f["sent"].get<int64_t>(), 2 * 18) << f.dump(2);
  EXPECT_LE(f["sent"].get<int64_t>(), 2 * 23) << f.dump(2);
  // The first episode's steps went out before its plan was made: they were not held back.
  EXPECT_LT(f["send_seconds"].get<double>(), 1.6) << f.dump(2);
  EXPECT_EQ(f["steps"], f["sent"]) << f.dump(2);
  EXPECT_EQ(f["lost"], 0);
  EXPECT_EQ(f["unmatched"], 0);
  EXPECT_EQ(f["read_plans"], false);  // as RL workers: no Plan reader, no Plans counted
  EXPECT_EQ(f["plans"], 0);
}

// Lockstep workers that think between steps: each sends its next step think_ms after the last
// answer, so a worker's steps are at least that far apart.
TEST_F(LoadTest, LockstepWorkersThinkBetweenSteps) {
  StartServer(std::string(TEVIR_SOURCE_DIR) + "/reward_server/config/default.yaml");
  dds::Participant participant(dds_);
  LoadOptions o = Options(2, 1.0, 10);
  o.think_ms = 50.0;
  const json f = RunLoad(participant, o);
  EXPECT_EQ(f["mode"], "lockstep");
  EXPECT_EQ(f["think_ms"], 50.0);
  // One whole episode each (9 thoughts, 0.45 s), then steps until 1 s: at most 1 s / 50 ms
  // and the episode's 10 a worker. Without thinking 1 s gives each worker hundreds.
  EXPECT_GE(f["steps"].get<int64_t>(), 2 * 10) << f.dump(2);
  EXPECT_LE(f["steps"].get<int64_t>(), 2 * 21) << f.dump(2);
  EXPECT_GE(f["seconds"].get<double>(), 0.45) << f.dump(2);
  EXPECT_EQ(f["lost"], 0);
}

// A server whose queues hold one observation per worker: open-loop load beyond it is answered
// BUSY (counted), never lost or queued without bound; a lockstep load retries BUSY and gets
// every step rewarded.
TEST_F(LoadTest, FullQueuesAreAnsweredBusyAndNothingIsLost) {
  StartServer(WriteConfig(dir_, "  max_queue_per_worker: 1\n"));
  dds::Participant participant(dds_);
  LoadOptions o = Options(6, 0.5, 100);
  o.rate_hz = 200.0;
  const json open = RunLoad(participant, o);
  std::printf("open loop: %s\n", LoadSummary(open).c_str());
  EXPECT_GT(open["busy"].get<int64_t>(), 0) << open.dump(2);
  EXPECT_EQ(open["lost"], 0) << open.dump(2);
  EXPECT_EQ(open["unmatched"], 0);
  int64_t errors = 0;
  for (const auto& [name, n] : open["errors"].items()) errors += n.get<int64_t>();
  EXPECT_EQ(open["steps"].get<int64_t>() + open["busy"].get<int64_t>() + errors, open["sent"])
      << open.dump(2);

  o.rate_hz = 0.0;
  o.episode_steps = 20;
  const json lockstep = RunLoad(participant, o);
  std::printf("lockstep: %s\n", LoadSummary(lockstep).c_str());
  EXPECT_EQ(lockstep["lost"], 0) << lockstep.dump(2);
  EXPECT_TRUE(lockstep["errors"].empty()) << lockstep.dump(2);
  EXPECT_EQ(lockstep["steps"].get<int64_t>() + lockstep["busy"].get<int64_t>(), lockstep["sent"]);
  EXPECT_GE(lockstep["steps"].get<int64_t>(), 6 * 20);
}

TEST_F(LoadTest, BadOptionsAndNoServerAreRefused) {
  dds::Participant participant(dds_);
  LoadOptions o;
  o.encoding = "bmp";
  EXPECT_THROW(RunLoad(participant, o), InvalidArgument);
  o.encoding = "raw";
  o.rate_hz = -1;
  EXPECT_THROW(RunLoad(participant, o), InvalidArgument);
  o.rate_hz = 0;
  o.think_ms = -1;
  EXPECT_THROW(RunLoad(participant, o), InvalidArgument);
  o.think_ms = 5;
  o.rate_hz = 20;  // thinking is for lockstep workers
  EXPECT_THROW(RunLoad(participant, o), InvalidArgument);
  o.think_ms = 0;
  o.rate_hz = 0;
  o.server_wait_s = 0.5;
  EXPECT_THROW(RunLoad(participant, o), TimeoutError);
  const Result r = RunCommand(std::string(TEVIR_LOAD_BIN) + DdsArgs() + " --server-wait 0.5 2>&1");
  EXPECT_EQ(r.exit_code, 3) << r.out;
  EXPECT_NE(r.out.find("no tevir-server heard"), std::string::npos) << r.out;
}

// `tevir-server status`: a running server's heartbeat as JSON, exit 3 when none is heard.
TEST_F(LoadTest, StatusCommandReadsTheHeartbeat) {
  Result none =
      RunCommand(std::string(TEVIR_SERVER_BIN) + " status" + DdsArgs() + " --timeout 0.5 2>&1");
  EXPECT_EQ(none.exit_code, 3) << none.out;
  StartServer(std::string(TEVIR_SOURCE_DIR) + "/reward_server/config/default.yaml");
  const Result r =
      RunCommand(std::string(TEVIR_SERVER_BIN) + " status" + DdsArgs() + " --timeout 30 --json");
  ASSERT_EQ(r.exit_code, 0) << r.out << server_->Log();
  const json s = json::parse(r.out.substr(0, r.out.find('\n')));
  EXPECT_EQ(s["server_id"], "tevir-default");
  EXPECT_GT(s["rss_mb"].get<double>(), 50.0);
  EXPECT_GT(s["cpu_s"].get<double>(), 0.0);
  EXPECT_EQ(s["workers"], 2);
}

}  // namespace
}  // namespace tevir::clients
