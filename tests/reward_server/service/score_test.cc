#include "reward_server/service/score.h"

#include <cmath>

#include <gtest/gtest.h>

#include "base/check.h"

namespace tevir {
namespace {

using nlohmann::json;

// The fixture of docs/reward.md (views a, b weighted 1, 3; H = 3), in the JSON format.
json Fixture() {
  return json::parse(R"({
    "params": {"theta": 0.7, "alpha": 0.5, "weights": {"a": 1, "b": 3}, "use_sparse": false},
    "plan": [{"a": [1, 0], "b": [1, 0]}, {"a": [0, 1], "b": [1, 0]}, {"a": [0, 1], "b": [0, 1]}],
    "trajectory": [{"a": [1, 0], "b": [1, 0]}, {"a": [1, 1], "b": [1, 0]},
                   {"a": [0, 1], "b": [0, 1], "sparse": 0.0}, {"a": [1, 0], "b": [0, -1]}]
  })");
}

// The scoring command reproduces the hand-computed fixture, with m before the update.
TEST(ScoreTest, HandComputedFixture) {
  const json out = ScoreTrajectory(Fixture());
  ASSERT_EQ(out.size(), 4u);
  EXPECT_EQ(out[0]["m"], 1);
  EXPECT_EQ(out[1]["m"], 2);
  EXPECT_EQ(out[2]["m"], 3);
  EXPECT_EQ(out[2]["h_star"], 2);
  EXPECT_NEAR(out[1]["dist"].get<double>(), (1.0 / std::sqrt(2.0) + 3.0) / 4.0, 1e-6);
  EXPECT_NEAR(out[2]["total"].get<double>(), 3.0, 1e-6);
  EXPECT_NEAR(out[3]["total"].get<double>(), 0.25, 1e-6);
  EXPECT_EQ(out[3]["expl"], 0.0);
  EXPECT_EQ(out[3]["step"], 3);
}

// Per-frame thresholds: θ_1 = 0.95 holds the pointer where θ = 0.7 let it move.
TEST(ScoreTest, PerFrameThresholds) {
  json in = Fixture();
  in["params"]["theta_frames"] = {0.7, 0.95, 0.7};
  const json out = ScoreTrajectory(in);
  EXPECT_EQ(out[1]["m"], 2);
  EXPECT_EQ(out[2]["m"], 2);
  in["params"]["theta_frames"] = "high";
  EXPECT_THROW(ScoreTrajectory(in), InvalidArgument);
  in["params"]["theta_frames"] = {0.7, 0.9};  // H = 3 frames
  EXPECT_THROW(ScoreTrajectory(in), InvalidArgument);
}

// With use_sparse the given sparse reward replaces the indicator.
TEST(ScoreTest, TevirPlus) {
  json in = Fixture();
  in["params"]["use_sparse"] = true;
  EXPECT_NEAR(ScoreTrajectory(in)[2]["prog"].get<double>(), 1.0, 1e-6);
}

// With centred every σ compares latents minus the plan's per-view mean.
TEST(ScoreTest, Centred) {
  const json in = json::parse(R"({"params": {"theta": 0.9, "centred": true},
      "plan": [{"a": [10, 1]}, {"a": [10, -1]}],
      "trajectory": [{"a": [10, 1]}, {"a": [10, -1]}]})");
  const json out = ScoreTrajectory(in);
  EXPECT_NEAR(out[0]["dist"].get<double>(), 1.0, 1e-6);
  EXPECT_NEAR(out[0]["prog"].get<double>(), 0.0, 1e-6);  // centred σ to the final frame: −1
  EXPECT_NEAR(out[1]["dist"].get<double>(), 1.0, 1e-6);
  EXPECT_EQ(out[1]["h_star"], 1);
  json bad = in;
  bad["params"]["centred"] = 1;
  EXPECT_THROW(ScoreTrajectory(bad), InvalidArgument);
}

// With unlock_ahead, reaching a locked frame unlocks the plan up to it.
TEST(ScoreTest, UnlockAhead) {
  json in = json::parse(R"({"params": {"theta": 0.99},
      "plan": [{"a": [1, 0]}, {"a": [0.8, 0.6]}, {"a": [0, 1]}],
      "trajectory": [{"a": [1, 0]}, {"a": [0, 1]}, {"a": [0, 1]}]})");
  // The paper's rule: M reaches 2 and stays; the last step compares with ẑ_0 and ẑ_1 only.
  json out = ScoreTrajectory(in);
  EXPECT_EQ(out[2]["m"], 2);
  EXPECT_EQ(out[2]["h_star"], 1);
  in["params"]["unlock_ahead"] = true;
  out = ScoreTrajectory(in);
  EXPECT_EQ(out[2]["m"], 3);
  EXPECT_EQ(out[2]["h_star"], 2);
  EXPECT_NEAR(out[2]["dist"].get<double>(), 1.0, 1e-6);
  in["params"]["unlock_ahead"] = "yes";
  EXPECT_THROW(ScoreTrajectory(in), InvalidArgument);
}

// progress_between's start: the plan's neighbouring frames, or where the episode stood.
TEST(ScoreTest, ProgressBetweenFromReached) {
  json in = json::parse(R"({"params": {"theta_frames": [0.999, 0.95], "alpha": 0.5,
                                       "progress_between": true},
      "plan": [{"a": [1, 0]}, {"a": [0.8, 0.6]}],
      "trajectory": [{"a": [0.95, 0.2]}]})");
  const double s = (0.8 * 0.95 + 0.6 * 0.2) / std::hypot(0.95, 0.2);  // σ(z_0, ẑ_1)
  EXPECT_NEAR(ScoreTrajectory(in)[0]["prog"].get<double>(), 0.5 * (s - 0.8) / 0.2, 1e-5);
  in["params"]["between_from"] = "reached";  // the first step is its own anchor: f = 0
  EXPECT_NEAR(ScoreTrajectory(in)[0]["prog"].get<double>(), 0.0, 1e-6);
  in["params"]["between_from"] = "sideways";
  EXPECT_THROW(ScoreTrajectory(in), InvalidArgument);
  in["params"]["between_from"] = 1;
  EXPECT_THROW(ScoreTrajectory(in), InvalidArgument);
}

// success_theta replaces θ_{H−1} in the success term (no projection offline: the same σ).
TEST(ScoreTest, SuccessTheta) {
  json in = json::parse(R"({"params": {"theta": 0.9, "alpha": 0.5},
      "plan": [{"a": [1, 0]}, {"a": [0.8, 0.6]}],
      "trajectory": [{"a": [0.9, 0.6]}]})");
  // σ(z, ẑ_1) = (0.72 + 0.36) / hypot(0.9, 0.6) ≈ 0.9985: above 0.9, below 0.999.
  EXPECT_NEAR(ScoreTrajectory(in)[0]["prog"].get<double>(), 1.0, 1e-6);
  in["params"]["success_theta"] = 0.999;
  EXPECT_NEAR(ScoreTrajectory(in)[0]["prog"].get<double>(), 0.0, 1e-6);
  in["params"]["success_theta"] = "high";
  EXPECT_THROW(ScoreTrajectory(in), InvalidArgument);
}

// progress_from: pointer pays α·(M_{t+1} − 1): the unlocking step already counts its frame.
TEST(ScoreTest, ProgressFromPointer) {
  json in = json::parse(R"({"params": {"theta": 0.9, "alpha": 0.5, "progress_from": "pointer"},
      "plan": [{"a": [1, 0]}, {"a": [0, 1]}, {"a": [-1, 0]}],
      "trajectory": [{"a": [1, 0]}, {"a": [1, 0]}]})");
  const json out = ScoreTrajectory(in);
  EXPECT_NEAR(out[0]["prog"].get<double>(), 0.5, 1e-6);  // frame 1 unlocked on step 0
  EXPECT_NEAR(out[1]["prog"].get<double>(), 0.5, 1e-6);
  EXPECT_EQ(out[1]["h_star"], 0);
  in["params"]["progress_from"] = "hstar";
  EXPECT_THROW(ScoreTrajectory(in), InvalidArgument);
  in["params"]["progress_from"] = 2;
  EXPECT_THROW(ScoreTrajectory(in), InvalidArgument);
}

// dist_to: farthest compares with ẑ_{M_t−1}: on step 1 that is ẑ_1, unlocked on step 0.
TEST(ScoreTest, DistToFarthest) {
  json in = json::parse(R"({"params": {"theta": 0.9, "alpha": 0.5, "dist_to": "farthest"},
      "plan": [{"a": [1, 0]}, {"a": [0, 1]}, {"a": [-1, 0]}],
      "trajectory": [{"a": [1, 0]}, {"a": [1, 0]}]})");
  json out = ScoreTrajectory(in);
  EXPECT_NEAR(out[0]["dist"].get<double>(), 1.0, 1e-6);
  EXPECT_NEAR(out[1]["dist"].get<double>(), 0.0, 1e-6);  // σ((1, 0), (0, 1))
  EXPECT_EQ(out[1]["h_star"], 0);
  in["params"]["dist_to"] = "argmax";
  out = ScoreTrajectory(in);
  EXPECT_NEAR(out[1]["dist"].get<double>(), 1.0, 1e-6);
  in["params"]["dist_to"] = "last";
  EXPECT_THROW(ScoreTrajectory(in), InvalidArgument);
  in["params"]["dist_to"] = true;
  EXPECT_THROW(ScoreTrajectory(in), InvalidArgument);
}

// Without weights, the plan's views are used with weight 1; any number of views works.
TEST(ScoreTest, DefaultWeightsAndOneView) {
  const json in = json::parse(R"({"plan": [{"only": [1, 2, 3]}],
                                  "trajectory": [{"only": [2, 4, 6]}]})");
  const json out = ScoreTrajectory(in);
  EXPECT_NEAR(out[0]["dist"].get<double>(), 1.0, 1e-6);
  EXPECT_NEAR(out[0]["prog"].get<double>(), 1.0, 1e-6);  // θ 0.8 default, σ = 1 > θ
}

// Each kind of bad input is refused with a message that says where.
TEST(ScoreTest, BadInputIsNamed) {
  auto message = [](json in) {
    try {
      ScoreTrajectory(in);
    } catch (const InvalidArgument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  json ragged = Fixture();
  ragged["trajectory"][1]["a"] = {1, 0, 0};
  EXPECT_NE(message(ragged).find("trajectory[1].a has 3 elements"), std::string::npos)
      << message(ragged);
  json missing = Fixture();
  missing["plan"][2].erase("b");
  EXPECT_NE(message(missing).find("plan[2] has no view 'b'"), std::string::npos);
  json zero = Fixture();
  zero["trajectory"][0]["b"] = {0, 0};
  EXPECT_NE(message(zero).find("trajectory[0].b: zero vector"), std::string::npos);
  json empty = Fixture();
  empty["plan"] = json::array();
  EXPECT_NE(message(empty).find("H >= 1"), std::string::npos);
  json nan_like = Fixture();
  nan_like["trajectory"][0]["a"] = {"x", 1};
  EXPECT_NE(message(nan_like).find("must be a number"), std::string::npos);
  json weights = Fixture();
  weights["params"]["weights"] = {{"a", 0}, {"b", 0}};
  EXPECT_NE(message(weights).find("not all be zero"), std::string::npos);
  EXPECT_NE(message(json::array()).find("JSON object"), std::string::npos);
  for (const char* key : {"use_sparse", "centred", "unlock_ahead", "progress_between"}) {
    json flag = Fixture();
    flag["params"][key] = 1;
    EXPECT_NE(message(flag).find(std::string("params.") + key + " must be a boolean"),
              std::string::npos)
        << key << ": " << message(flag);
  }
}

}  // namespace
}  // namespace tevir
