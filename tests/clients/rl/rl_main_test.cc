// tevir-rl end to end: a training run against a real tevir-server (the default bundle) and a
// real tevir-sim, with the server killed (SIGKILL) mid-run and started again.

#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "clients/child_peer.h"

namespace {

namespace fs = std::filesystem;
using tevir::clients::ChildPeer;

std::string Read(const fs::path& p) {
  std::ifstream in(p);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

std::vector<std::string> ServerArgs(int domain, const std::string& tag) {
  return {TEVIR_SERVER_BIN, "serve",
          "--config",       TEVIR_SOURCE_DIR "/reward_server/config/default.yaml",
          "--domain",       std::to_string(domain),
          "--tag",          tag,
          "--log-level",    "warn"};
}

// The worker outlives a server killed with SIGKILL: the episodes in flight end as lost, the
// transitions without a reward are dropped and counted, the next episodes wait for the new
// server, and the run reaches its budget with every evaluation.
TEST(TevirRlTest, SurvivesAServerKillAndKeepsTraining) {
  const fs::path dir = fs::temp_directory_path() / ("tevir_rl_kill_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const int domain = 90 + getpid() % 50;
  const std::string tag = "tevir-rl-test-" + std::to_string(getpid());
  auto server =
      std::make_unique<ChildPeer>(ServerArgs(domain, tag), (dir / "server1.log").string());
  ChildPeer bridge({TEVIR_SIM_BIN, "serve", "--domain", std::to_string(domain), "--tag", tag,
                    "--prefix", "rl", "--envs", "4", "--max-steps", "60"},
                   (dir / "sim.log").string());
  ChildPeer rl({TEVIR_RL_BIN,
                "train",
                "--connect",
                "--domain",
                std::to_string(domain),
                "--tag",
                tag,
                "--task",
                "drawer-open",
                "--mode",
                "tevir",
                "--steps",
                "2400",
                "--envs",
                "4",
                "--max-episode-steps",
                "60",
                "--random-steps",
                "300",
                "--eval-every",
                "1200",
                "--eval-episodes",
                "2",
                "--hidden",
                "32",
                "--batch",
                "32",
                "--out",
                (dir / "run").string()},
               (dir / "rl.log").string());
  // Kill the server once training is under way (after the step-0 evaluation). An environment
  // waiting for its episode's plan when the server dies loses nothing (the new server plans
  // it), so 4 environments with 60-step episodes make it near certain that some episode is in
  // flight: with 2 and 30 steps, both were once between episodes on a fast machine. 2400 steps
  // with evaluations 1200 apart keep the kill (2 s in, a few hundred steps) inside training:
  // with 900 steps and evaluations every 450, a fast machine was evaluating or done by then.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (Read(dir / "rl.log").find("eval at 0 ") == std::string::npos) {
    ASSERT_TRUE(rl.Running()) << Read(dir / "rl.log");
    ASSERT_LT(std::chrono::steady_clock::now(), deadline) << Read(dir / "rl.log");
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  std::this_thread::sleep_for(std::chrono::seconds(2));
  ASSERT_TRUE(rl.Running()) << Read(dir / "rl.log");
  kill(server->pid(), SIGKILL);
  server->Stop();
  std::this_thread::sleep_for(std::chrono::seconds(4));
  server = std::make_unique<ChildPeer>(ServerArgs(domain, tag), (dir / "server2.log").string());
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(100);
  while (rl.Running()) {
    ASSERT_LT(std::chrono::steady_clock::now(), end) << Read(dir / "rl.log");
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  const std::string log = Read(dir / "rl.log");
  ASSERT_EQ(rl.exit_code(), 0) << log;
  const nlohmann::json s = nlohmann::json::parse(Read(dir / "run" / "summary.json"));
  EXPECT_TRUE(s["finished"].get<bool>()) << s.dump();
  // Lost episodes' unused steps are made up by whole episodes (60 steps each).
  EXPECT_GE(s["env_steps"].get<int64_t>(), 2400) << s.dump();
  EXPECT_LT(s["env_steps"].get<int64_t>(), 2400 + 4 * 60 * 2) << s.dump();
  EXPECT_GE(s["lost_episodes"].get<int64_t>(), 1) << s.dump() << log;
  EXPECT_GE(s["dropped_by_status"].value("LOST", int64_t{0}), 1) << s.dump();
  int rows = 0;
  std::ifstream metrics(dir / "run" / "metrics.jsonl");
  for (std::string line; std::getline(metrics, line);) ++rows;
  EXPECT_GE(rows, 3) << log;  // at 0, 1200, 2400 (and at the made-up end) env steps
  EXPECT_LE(rows, 4) << log;
  EXPECT_TRUE(fs::exists(dir / "run" / "checkpoint" / "agent.pt"));
  // The report names the server the rewards came from (joined here, not started).
  const std::string report = Read(dir / "run" / "report.md");
  EXPECT_NE(report.find("Reward server: "), std::string::npos) << report;
  EXPECT_NE(report.find("a running server (--connect)"), std::string::npos) << report;

  // `tevir-rl trace` replays the run's actor and the scripted expert against the same peers,
  // one line per episode, every step with the Reward's components.
  for (const std::string& policy : {(dir / "run").string(), std::string("expert")}) {
    const fs::path out = dir / (policy == "expert" ? "expert.jsonl" : "actor.jsonl");
    const std::string cmd = "timeout 120 " + std::string(TEVIR_RL_BIN) +
                            " trace --connect --domain " + std::to_string(domain) + " --tag " +
                            tag + " --task drawer-open --max-episode-steps 30 --episodes 2" +
                            " --policy " + policy + " --out " + out.string() + " > " +
                            (dir / "trace.log").string() + " 2>&1";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << Read(dir / "trace.log");
    std::ifstream in(out);
    std::vector<nlohmann::json> episodes;
    for (std::string line; std::getline(in, line);) episodes.push_back(nlohmann::json::parse(line));
    ASSERT_EQ(episodes.size(), 2u) << policy;
    EXPECT_EQ(episodes[1]["seed"], 5001);
    const nlohmann::json& steps = episodes[0]["steps"];
    ASSERT_EQ(steps.size(), 31u) << policy;  // the reset and 30 steps
    int rewarded = 0;
    for (size_t t = 1; t < steps.size(); ++t) {
      EXPECT_EQ(steps[t]["action"].size(), 4u);
      EXPECT_EQ(steps[t]["state"].size(), 11u);
      if (steps[t]["rewarded"].get<bool>()) {
        ++rewarded;
        EXPECT_GE(steps[t]["m"].get<int>(), 1);
        EXPECT_LT(steps[t]["h_star"].get<int>(), steps[t]["m"].get<int>());
      }
    }
    EXPECT_EQ(rewarded, 30) << policy;
  }
  // A folder without a checkpoint is refused by name.
  const std::string bad = std::string(TEVIR_RL_BIN) + " trace --connect --domain " +
                          std::to_string(domain) + " --tag " + tag + " --policy " +
                          (dir / "nothing").string() + " --out " + (dir / "x.jsonl").string() +
                          " > " + (dir / "bad.log").string() + " 2>&1";
  EXPECT_NE(std::system(bad.c_str()), 0);
  EXPECT_NE(Read(dir / "bad.log").find("holds no tevir-rl checkpoint"), std::string::npos)
      << Read(dir / "bad.log");
  fs::remove_all(dir);
}

// An unknown task is refused before any peer starts, with the list of known ones.
TEST(TevirRlTest, RefusesAnUnknownTask) {
  const fs::path log = fs::temp_directory_path() / ("tevir_rl_bad_" + std::to_string(getpid()));
  const std::string cmd = std::string(TEVIR_RL_BIN) + " train --task no-such-task --out " +
                          log.string() + ".out > " + log.string() + " 2>&1";
  EXPECT_NE(std::system(cmd.c_str()), 0);
  EXPECT_NE(Read(log).find("unknown task 'no-such-task'"), std::string::npos) << Read(log);
  fs::remove(log);
  fs::remove_all(log.string() + ".out");
}

}  // namespace
