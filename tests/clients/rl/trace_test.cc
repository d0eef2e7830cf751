// tevir-rl trace's scripted policies: the hold policy, parsed from "hold:X,Y,...", drives the
// first state entries to the target and keeps them there; the replay policy, "replay:FILE",
// repeats a trace's actions seed by seed.

#include "clients/rl/trace.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "base/check.h"
#include "tests/clients/rl/point_mass.h"

namespace tevir::rl {
namespace {

TEST(TraceTest, HoldPolicyDrivesTheStateToItsTargetAndStays) {
  const TracePolicy hold = ParseHoldPolicy("hold:0.5,-0.25");
  EXPECT_EQ(hold.kind, TracePolicy::kHold);
  EXPECT_EQ(hold.name, "hold:0.5,-0.25");
  TracePolicy policy = hold;
  policy.hold_gain = 3.0;  // the point mass moves 0.15 per unit action: 0.45 of the distance
  testing::PointMass env(40);
  const nlohmann::json e = TraceEpisode(&env, policy, 3);
  const nlohmann::json& steps = e["steps"];
  ASSERT_EQ(steps.size(), 41u);
  // From anywhere in [-1, 1]^2 the target is reached within 20 steps, and held.
  for (size_t t = 20; t < steps.size(); ++t) {
    const std::vector<double> s = steps[t]["state"].get<std::vector<double>>();
    EXPECT_NEAR(s[0], 0.5, 0.02) << "step " << t;
    EXPECT_NEAR(s[1], -0.25, 0.02) << "step " << t;
  }
}

// With waypoints the state passes each one in order (within kWaypointReached) before it
// settles on the last point.
TEST(TraceTest, HoldPolicyVisitsItsWaypointsInOrder) {
  TracePolicy policy = ParseHoldPolicy("hold:0.6,0.6/-0.6,0.6/-0.6,-0.6");
  ASSERT_EQ(policy.via.size(), 2u);
  EXPECT_EQ(policy.hold, (std::vector<double>{-0.6, -0.6}));
  policy.hold_gain = 3.0;
  testing::PointMass env(80);
  const nlohmann::json e = TraceEpisode(&env, policy, 4);
  const std::vector<std::vector<double>> points = {{0.6, 0.6}, {-0.6, 0.6}, {-0.6, -0.6}};
  std::vector<size_t> first(points.size(), 0);
  for (size_t k = 0; k < points.size(); ++k) {
    for (size_t t = 0; t < e["steps"].size() && first[k] == 0; ++t) {
      const std::vector<double> s = e["steps"][t]["state"].get<std::vector<double>>();
      if (std::abs(s[0] - points[k][0]) < 0.02 && std::abs(s[1] - points[k][1]) < 0.02) {
        first[k] = t;
      }
    }
    EXPECT_GT(first[k], 0u) << "waypoint " << k << " never reached";
    if (k > 0) {
      EXPECT_GT(first[k], first[k - 1]) << "waypoint " << k << " before " << k - 1;
    }
  }
  const std::vector<double> end = e["steps"].back()["state"].get<std::vector<double>>();
  EXPECT_NEAR(end[0], -0.6, 0.02);
  EXPECT_NEAR(end[1], -0.6, 0.02);
}

TEST(TraceTest, HoldPolicyRefusesWhatIsNotATarget) {
  for (const char* bad : {"hold:", "hold:1,,2", "hold:1,x", "hold:1,nan", "hold 1,2", "1,2,3",
                          "hold:1,2/", "hold:/1,2", "hold:1,2/3", "hold:1,2//3,4"}) {
    EXPECT_THROW(ParseHoldPolicy(bad), InvalidArgument) << bad;
  }
  testing::PointMass env(5);
  // More numbers than the environment has actions.
  EXPECT_THROW(TraceEpisode(&env, ParseHoldPolicy("hold:0,0,0"), 1), InvalidArgument);
}

// The point mass is deterministic for a seed and actions, so a replayed random episode must
// retrace the recorded one state for state, and an episode of another seed must be refused.
TEST(TraceTest, ReplayPolicyRetracesARecordedEpisode) {
  testing::PointMass env(30);
  TracePolicy random;
  random.kind = TracePolicy::kRandom;
  random.name = "random";
  const nlohmann::json a = TraceEpisode(&env, random, 11);
  const nlohmann::json b = TraceEpisode(&env, random, 12);
  const std::string path =
      (std::filesystem::temp_directory_path() / "tevir-trace-test-replay.jsonl").string();
  {
    std::ofstream out(path);
    out << a.dump() << "\n" << b.dump() << "\n";
  }
  const TracePolicy replay = ParseReplayPolicy("replay:" + path);
  EXPECT_EQ(replay.kind, TracePolicy::kReplay);
  EXPECT_EQ(replay.replay.size(), 2u);
  for (const nlohmann::json* recorded : {&b, &a}) {
    const nlohmann::json again = TraceEpisode(&env, replay, (*recorded)["seed"].get<uint64_t>());
    ASSERT_EQ(again["steps"].size(), (*recorded)["steps"].size());
    for (size_t t = 0; t < again["steps"].size(); ++t) {
      EXPECT_EQ(again["steps"][t]["state"], (*recorded)["steps"][t]["state"]) << "step " << t;
    }
  }
  EXPECT_THROW(TraceEpisode(&env, replay, 13), InvalidArgument);  // no episode of seed 13
  // A longer episode than the one recorded runs out of actions.
  testing::PointMass longer(31);
  EXPECT_THROW(TraceEpisode(&longer, replay, 11), InvalidArgument);
  std::filesystem::remove(path);
}

TEST(TraceTest, ReplayPolicyRefusesWhatIsNotATrace) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path();
  EXPECT_THROW(ParseReplayPolicy("replay:"), InvalidArgument);
  EXPECT_THROW(ParseReplayPolicy("replay:" + (dir / "tevir-no-such-trace.jsonl").string()),
               InvalidArgument);
  const std::string path = (dir / "tevir-trace-test-bad.jsonl").string();
  const auto write = [&](const std::string& text) { std::ofstream(path) << text; };
  write("");
  EXPECT_THROW(ParseReplayPolicy("replay:" + path), InvalidArgument);  // no episode
  write("{\"seed\": 1}\n");
  EXPECT_THROW(ParseReplayPolicy("replay:" + path), InvalidArgument);  // no steps
  write("not json\n");
  EXPECT_THROW(ParseReplayPolicy("replay:" + path), InvalidArgument);
  write("{\"seed\": 1, \"steps\": []}\n{\"seed\": 1, \"steps\": []}\n");
  EXPECT_THROW(ParseReplayPolicy("replay:" + path), InvalidArgument);  // seed twice
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace tevir::rl
