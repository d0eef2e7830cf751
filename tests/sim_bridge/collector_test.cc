#include "sim_bridge/collector.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "reward_server/model/demonstration.h"

namespace tevir::sim {
namespace {

namespace fs = std::filesystem;

// One episode of `task` on `seed` collected into a fresh folder under `name`: its episode.json,
// and state(t), the 11 values of frame t.
struct OneEpisode {
  fs::path dir;
  nlohmann::json meta;
  std::vector<double> state(int t) const {
    return meta["trajectory"][static_cast<size_t>(t)]["state"].get<std::vector<double>>();
  }
};

// Distance between the hands (state[0..2]) of two states, metres.
double HandDistance(const std::vector<double>& a, const std::vector<double>& b) {
  double d = 0;
  for (int i = 0; i < 3; ++i) d += (a[i] - b[i]) * (a[i] - b[i]);
  return std::sqrt(d);
}

OneEpisode CollectOne(const std::string& name, CollectOptions o, const std::string& task,
                      uint64_t seed) {
  OneEpisode e;
  e.dir = fs::temp_directory_path() / (name + "_" + std::to_string(::getpid()));
  fs::remove_all(e.dir);
  o.tasks = {task};
  o.episodes = 1;
  o.first_seed = seed;
  o.out_dir = e.dir.string();
  EXPECT_EQ(CollectDataset(o)[0].successes, 1);
  char folder[16];
  std::snprintf(folder, sizeof(folder), "%06llu", static_cast<unsigned long long>(seed));
  std::ifstream(e.dir / task / folder / "episode.json") >> e.meta;
  return e;
}

// The collector writes loadable demonstrations with the per-step record in episode.json.
TEST(CollectorTest, WritesDataset) {
  const fs::path dir = fs::temp_directory_path() / ("tevir_collect_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  CollectOptions o;
  o.tasks = {"button-press"};
  o.episodes = 2;
  o.first_seed = 5;
  o.after_success = 3;
  o.out_dir = dir.string();
  int calls = 0;
  const auto summaries = CollectDataset(o, [&](const std::string&, int, int) { ++calls; });
  EXPECT_EQ(calls, 2);
  ASSERT_EQ(summaries.size(), 1u);
  EXPECT_EQ(summaries[0].successes, 2);
  const fs::path ep = dir / "button-press" / "000005";
  const Demonstration demo = LoadDemonstration(ep.string(), {"left", "top", "close"});
  EXPECT_GE(demo.success_step, 1);
  EXPECT_EQ(static_cast<int>(demo.frames.size()), demo.success_step + 4);
  EXPECT_EQ(demo.frames[0][0].width, 64);
  EXPECT_EQ(demo.text, "Press a button.");
  nlohmann::json meta;
  std::ifstream(ep / "episode.json") >> meta;
  EXPECT_EQ(meta["task"], "button-press");
  EXPECT_EQ(meta["seed"], 5);
  ASSERT_EQ(meta["trajectory"].size(), demo.frames.size());
  EXPECT_EQ(meta["trajectory"][1]["action"].size(), 4u);
  EXPECT_EQ(meta["trajectory"][1]["state"].size(), 11u);
  fs::remove_all(dir);
}

// Wander frames follow the kept ones in a successful episode: the hand leaves the expert's
// path for random waypoints inside the box, the drawer stays open, and the same seed wanders the
// same way.
TEST(CollectorTest, WanderFramesFollowASuccess) {
  CollectOptions o;
  o.after_success = 2;
  o.wander = 40;
  const OneEpisode e = CollectOne("tevir_wander", o, "drawer-open", 7);
  const nlohmann::json& meta = e.meta;
  const fs::path& dir = e.dir;
  const int success = meta["success_step"];
  ASSERT_GE(success, 1);
  EXPECT_EQ(meta["wander_from"], success + 3);
  ASSERT_EQ(meta["steps"], success + 3 + 40);
  ASSERT_EQ(meta["trajectory"].size(), static_cast<size_t>(success + 3 + 40));
  const auto state = [&](int t) { return e.state(t); };
  const std::vector<double> start = state(success + 2), end = state(success + 2 + 40);
  EXPECT_GT(HandDistance(end, start), 0.05) << "the hand stayed where the expert left it";
  const double open = state(success)[7];
  EXPECT_NEAR(end[7], open, 0.6 * std::abs(open - state(0)[7]) + 1e-3);
  std::ifstream index(dir / "dataset.json");
  EXPECT_EQ(nlohmann::json::parse(index)["wander"], 40);
  fs::remove_all(dir);

  Wanderer a(3), b(3);
  for (int k = 0; k < 60; ++k) {
    const std::array<double, 3> hand = {0.0, 0.6, 0.2};
    const auto x = a.Action(hand);
    EXPECT_EQ(x, b.Action(hand));
    for (int i = 0; i < 3; ++i) {
      EXPECT_GE(a.waypoint()[i], Wanderer::kLow[i]);
      EXPECT_LE(a.waypoint()[i], Wanderer::kHigh[i]);
      EXPECT_LE(std::abs(x[i]), 1.0);
    }
    EXPECT_EQ(std::abs(x[3]), 1.0);
  }
  CollectOptions bad = o;
  bad.tasks = {"drawer-open"};
  bad.out_dir = dir.string();
  bad.wander = -1;
  EXPECT_THROW(CollectDataset(bad), std::exception);
}

// Undone frames follow the wander frames: the scene is reset to the episode's first state, so
// the first undone frame is frame 0 again, the button stays unpressed, and the hand goes to
// waypoints in the box around its pose at the success, reaching further into it than it started.
TEST(CollectorTest, UndoneFramesReplayTheResetAroundTheSuccessPose) {
  CollectOptions o;
  o.after_success = 1;
  o.wander = 5;
  o.undone = 50;
  const OneEpisode e = CollectOne("tevir_undone", o, "button-press", 4);
  const nlohmann::json& meta = e.meta;
  const fs::path& dir = e.dir;
  const int success = meta["success_step"];
  ASSERT_GE(success, 1);
  const int from = success + 2 + 5;
  EXPECT_EQ(meta["wander_from"], success + 2);
  EXPECT_EQ(meta["undone_from"], from);
  ASSERT_EQ(meta["steps"], from + 50);
  ASSERT_EQ(meta["trajectory"].size(), static_cast<size_t>(from + 50));
  const auto state = [&](int t) { return e.state(t); };
  EXPECT_EQ(state(from), state(0));
  EXPECT_EQ(meta["trajectory"][static_cast<size_t>(from)]["step"], 0);
  const std::vector<double> goal = state(success);
  const double travel = std::abs(goal[7] - state(0)[7]);
  ASSERT_GT(travel, 1e-3);
  double nearest = 1e9;
  for (int t = from; t < from + 50; ++t) {
    const std::vector<double> s = state(t);
    EXPECT_LT(std::abs(s[7] - state(0)[7]), 0.5 * travel)
        << "the undone frame " << t << " pressed the button";
    nearest = std::min(nearest, HandDistance(s, goal));
  }
  EXPECT_LT(nearest, 0.75 * HandDistance(state(0), goal));
  const nlohmann::json index = nlohmann::json::parse(std::ifstream(dir / "dataset.json"));
  EXPECT_EQ(index["undone"], 50);
  EXPECT_EQ(index["undone_spread"], 0.15);
  fs::remove_all(dir);

  // A box is clipped to the reach, with the undone frames' lower floor for z.
  Wanderer w(3, {-1.0, 0.5, -1.0}, {-0.3, 0.6, 0.07});
  for (int k = 0; k < 80; ++k) {
    w.Action({0.0, 0.6, 0.2});
    EXPECT_GE(w.waypoint()[0], Wanderer::kLow[0]);
    EXPECT_LE(w.waypoint()[0], -0.3);
    EXPECT_GE(w.waypoint()[1], 0.5);
    EXPECT_LE(w.waypoint()[1], 0.6);
    EXPECT_GE(w.waypoint()[2], Wanderer::kUndoneLowZ);
    EXPECT_LE(w.waypoint()[2], 0.07);
  }
  CollectOptions bad = o;
  bad.tasks = {"button-press"};
  bad.out_dir = dir.string();
  bad.undone = -1;
  EXPECT_THROW(CollectDataset(bad), std::exception);
  bad.undone = 50;
  bad.undone_spread = 0;
  EXPECT_THROW(CollectDataset(bad), std::exception);
}

}  // namespace
}  // namespace tevir::sim
