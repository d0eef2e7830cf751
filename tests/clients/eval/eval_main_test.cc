// tevir-eval end to end on the --tiny bundle: trains it with tevir-train (seconds), then runs
// one task with two seeds, its own server and sim bridge, in robustness mode, and checks that
// the report holds every metric.

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace {

namespace fs = std::filesystem;

int Shell(const std::string& command) { return std::system(command.c_str()); }

TEST(TevirEvalTest, TinyBundleOneTaskTwoSeedsWritesEveryMetric) {
  const fs::path dir = fs::temp_directory_path() / ("tevir_eval_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  ASSERT_EQ(
      Shell(std::string(TEVIR_TRAIN_BIN) +
            " run --tiny --paraphrases " TEVIR_SOURCE_DIR "/models/text/paraphrases.json --work " +
            (dir / "work").string() + " --out " + (dir / "bundle").string() + " > " +
            (dir / "train.log").string() + " 2>&1"),
      0);
  const std::string log = (dir / "eval.log").string();
  const int rc = Shell(std::string(TEVIR_EVAL_BIN) + " --bundle " + (dir / "bundle").string() +
                       " --tasks drawer-open --episodes 2 --max-steps 30 --robustness --out " +
                       (dir / "report").string() + " > " + log + " 2>&1");
  std::ifstream log_in(log);
  const std::string log_text((std::istreambuf_iterator<char>(log_in)),
                             std::istreambuf_iterator<char>());
  ASSERT_EQ(rc, 0) << log_text;
  EXPECT_NE(log_text.find("[8/8]"), std::string::npos) << log_text;

  std::ifstream in(dir / "report" / "metrics.json");
  const nlohmann::json m = nlohmann::json::parse(in);
  for (const nlohmann::json* group : {&m["tasks"]["drawer-open"], &m["overall"]}) {
    ASSERT_TRUE(group->contains("auroc"));
    EXPECT_TRUE((*group)["voc"].is_number()) << group->dump();
    for (const char* b : {"expert", "noisy", "random", "mismatched"}) {
      EXPECT_TRUE((*group)["returns"][b].is_number()) << b << " " << group->dump();
    }
  }
  // Inside the episode: the pointer's final M of every behaviour, and the unlock timing's keys
  // (null when the 30-step expert did not succeed).
  for (const char* b : {"expert", "noisy", "random"}) {
    EXPECT_GE(m["overall"]["final_m"][b].get<double>(), 1.0) << b;
  }
  EXPECT_TRUE(m["overall"]["random_final_m"].is_number());
  EXPECT_TRUE(m["overall"].contains("unlock_time_error"));
  EXPECT_EQ(m["episodes"].size(), 8u);
  EXPECT_EQ(m["overall"]["errors"].get<int>(), 0);
  EXPECT_EQ(m["robustness"].size(), 10u);
  EXPECT_TRUE(m["robustness"]["noise 10 dB"]["overall"]["returns"]["expert"].is_number());
  for (const char* f :
       {"report.md", "report.html", "rewards-drawer-open.png", "plan-drawer-open.png"}) {
    EXPECT_TRUE(fs::exists(dir / "report" / f)) << f;
  }
  fs::remove_all(dir);
}

TEST(TevirEvalTest, RefusesAnUnknownTaskWithoutStartingAnything) {
  const fs::path out = fs::temp_directory_path() / ("tevir_eval_bad_" + std::to_string(::getpid()));
  const std::string cmd = std::string(TEVIR_EVAL_BIN) + " --tasks no-such-task --out " +
                          out.string() + " > " + out.string() + ".log 2>&1";
  EXPECT_NE(Shell(cmd), 0);
  std::ifstream in(out.string() + ".log");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("unknown task 'no-such-task'"), std::string::npos) << text;
  fs::remove_all(out);
  fs::remove(out.string() + ".log");
}

}  // namespace
