#include "sim_bridge/collector.h"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "reward_server/model/demonstration.h"

namespace tevir::sim {
namespace {

namespace fs = std::filesystem;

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

}  // namespace
}  // namespace tevir::sim
