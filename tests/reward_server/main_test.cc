// The tevir-server executable's offline scoring command, run as a user would.

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/support/run_command.h"

namespace tevir {
namespace {

using testing::RunCommand;
using Result = testing::CommandResult;

// `score` prints one JSON object per step, matching the fixture of docs/reward.md.
TEST(ServerMainTest, ScoresFixtureFile) {
  const Result r = RunCommand(std::string(TEVIR_SERVER_BIN) + " score " + TEVIR_TEST_DATA +
                              "/score_fixture.json");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const nlohmann::json out = nlohmann::json::parse(r.out);
  ASSERT_EQ(out.size(), 4u);
  EXPECT_EQ(out[2]["h_star"], 2);
  EXPECT_EQ(out[2]["m"], 3);
  EXPECT_NEAR(out[2]["total"].get<double>(), 3.0, 1e-9);
  for (const char* key : {"step", "dist", "prog", "expl", "total", "h_star", "m"}) {
    EXPECT_TRUE(out[0].contains(key)) << key;
  }
}

// Bad input: a clear message on stderr and exit status 2, nothing on stdout.
TEST(ServerMainTest, BadInputExitsNonZero) {
  const auto dir = std::filesystem::temp_directory_path();
  const std::string zero = (dir / ("tevir_zero_" + std::to_string(::getpid()) + ".json")).string();
  std::ofstream(zero) << R"({"plan": [{"a": [1, 0]}], "trajectory": [{"a": [0, 0]}]})";
  Result r = RunCommand(std::string(TEVIR_SERVER_BIN) + " score " + zero + " 2>&1");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("trajectory[0].a: zero vector"), std::string::npos) << r.out;
  std::ofstream(zero) << "{ not json";
  r = RunCommand(std::string(TEVIR_SERVER_BIN) + " score " + zero + " 2>&1");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("not valid JSON"), std::string::npos) << r.out;
  std::filesystem::remove(zero);
}

// `tevir-server bench` runs the default bundle's server with simulated workers on loopback and
// prints every figure it promises, with every step answered (reading the Plans, for plan_ms).
TEST(ServerMainTest, BenchPrintsItsFigures) {
  const Result r = RunCommand(std::string(TEVIR_SERVER_BIN) + " bench --workers 2 --seconds 1 " +
                              "--steps 5 --read-plans --json -c " + TEVIR_SOURCE_DIR +
                              "/reward_server/config/default.yaml 2>&1");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const nlohmann::json j = nlohmann::json::parse(r.out.substr(r.out.find('{')));
  for (const char* key : {"p50_ms", "p99_ms", "steps_per_s", "plan_ms", "rss_mb"}) {
    ASSERT_TRUE(j.contains(key)) << key << " in " << r.out;
    EXPECT_GT(j[key].get<double>(), 0.0) << key;
  }
  EXPECT_EQ(j["errors"], 0);
  EXPECT_GE(j["plans"].get<int>(), 2);
}

// The shipped fast config serves the shipped bundle through its fast encoder (docs/model.md,
// "Fast encoder"): bench-step reports its arithmetic, the manifest's, below the autoencoder's.
TEST(ServerMainTest, FastConfigUsesTheBundlesFastEncoder) {
  const Result r = RunCommand(std::string(TEVIR_SERVER_BIN) + " bench-step --runs 10 --json -c " +
                              TEVIR_SOURCE_DIR + "/reward_server/config/fast.yaml 2>&1");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const nlohmann::json j = nlohmann::json::parse(r.out.substr(r.out.find('{')));
  ASSERT_TRUE(j.contains("encoder_mflop")) << r.out;
  // Three views through the bundle's fast encoder, not its autoencoder.
  std::ifstream in(std::string(TEVIR_SOURCE_DIR) + "/models/default/manifest.json");
  const nlohmann::json fast = nlohmann::json::parse(in).at("fast_encoder");
  EXPECT_NEAR(j["encoder_mflop"].get<double>(), 3 * fast.at("mflop_per_image").get<double>(), 0.1)
      << r.out;
  EXPECT_LT(j["encoder_mflop"].get<double>(), 3 * fast.at("teacher_mflop_per_image").get<double>())
      << r.out;
}

}  // namespace
}  // namespace tevir
