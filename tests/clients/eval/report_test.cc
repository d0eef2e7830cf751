#include "clients/eval/report.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

namespace tevir::eval {
namespace {

namespace fs = std::filesystem;

EpisodeSummary Episode(const std::string& task, Behaviour b, double ret, bool success,
                       std::vector<double> rewards = {0.1, 0.2, 0.3}) {
  EpisodeSummary e;
  e.task = task;
  e.behaviour = b;
  e.ret = ret;
  e.success = success;
  e.rewards = std::move(rewards);
  return e;
}

std::vector<EpisodeSummary> Episodes() {
  return {Episode("a", Behaviour::kExpert, 10, true),
          Episode("a", Behaviour::kNoisy, 6, true),
          Episode("a", Behaviour::kNoisy, 7, false),  // a failure above a success
          Episode("a", Behaviour::kRandom, 2, false),
          Episode("a", Behaviour::kMismatched, 5, true, {0.3, 0.2, 0.1}),
          Episode("b", Behaviour::kExpert, 4, true, {0.3, 0.2, 0.1}),
          Episode("b", Behaviour::kRandom, 5, false)};
}

TEST(MetricsTest, TheIssuesShapeAndValues) {
  const nlohmann::json m = Metrics(Episodes());
  const nlohmann::json& a = m["tasks"]["a"];
  // Successes {10, 6} against failures {7, 2}: 3 of 4 pairs ordered.
  EXPECT_DOUBLE_EQ(a["auroc"].get<double>(), 0.75);
  EXPECT_DOUBLE_EQ(a["voc"].get<double>(), 1.0);  // the expert's rewards rise
  EXPECT_DOUBLE_EQ(a["returns"]["expert"].get<double>(), 10.0);
  EXPECT_DOUBLE_EQ(a["returns"]["noisy"].get<double>(), 6.5);
  EXPECT_DOUBLE_EQ(a["returns"]["random"].get<double>(), 2.0);
  EXPECT_DOUBLE_EQ(a["returns"]["mismatched"].get<double>(), 5.0);
  const nlohmann::json& b = m["tasks"]["b"];
  EXPECT_DOUBLE_EQ(b["auroc"].get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(b["voc"].get<double>(), -1.0);
  EXPECT_TRUE(b["returns"]["noisy"].is_null());  // none ran
  // Overall pools the episodes: successes {10, 6, 4} against failures {7, 2, 5}: 6 of 9.
  EXPECT_NEAR(m["overall"]["auroc"].get<double>(), 6.0 / 9.0, 1e-12);
  EXPECT_DOUBLE_EQ(m["overall"]["voc"].get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(m["overall"]["auroc_mean_over_tasks"].get<double>(), 0.375);
  EXPECT_EQ(m["overall"]["tasks_expert_above_random"].get<int>(), 1);
}

TEST(MetricsTest, EpisodesWithErrorsAreLeftOutAndCounted) {
  std::vector<EpisodeSummary> episodes = Episodes();
  episodes[3].error = "timeout";
  const nlohmann::json m = Metrics(episodes);
  EXPECT_EQ(m["tasks"]["a"]["errors"].get<int>(), 1);
  EXPECT_TRUE(m["tasks"]["a"]["returns"]["random"].is_null());
}

// The metrics inside an episode: unlock timing from the expert's M_t and first success, the
// final M per behaviour, the range per view (hand-computed: H = 4, T = 6, so e = 0, 2, 4, 6
// and u = 0, 1, 4, 7).
TEST(MetricsTest, InsideAnEpisode) {
  std::vector<EpisodeSummary> episodes = Episodes();
  for (EpisodeSummary& e : episodes) e.m = {1, 2, 2};
  EpisodeSummary& expert = episodes[0];
  expert.m = {1, 2, 2, 2, 3, 3, 3, 4, 4};
  expert.horizon = 4;
  expert.success_step = 6;
  expert.range_first_to_success = {0.5, 0.6};
  expert.range_neighbours = {0.9, 0.95};
  episodes[3].m = {1, 2, 3, 3};  // a's random episode ends at M = 3
  const nlohmann::json m = Metrics(episodes);
  const nlohmann::json& a = m["tasks"]["a"];
  EXPECT_DOUBLE_EQ(a["unlock_time_error"].get<double>(), 1.0 / 9.0);
  EXPECT_DOUBLE_EQ(a["unlock_ratio_median"].get<double>(), (1.0 + 7.0 / 6.0) / 2);
  EXPECT_EQ(a["unlock_episodes"].get<int>(), 1);
  EXPECT_DOUBLE_EQ(a["unlock_fraction"][3].get<double>(), 7.0 / 6.0);
  EXPECT_DOUBLE_EQ(a["expert_fraction"][3].get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(a["final_m"]["expert"].get<double>(), 4.0);
  EXPECT_DOUBLE_EQ(a["final_m"]["random"].get<double>(), 3.0);
  EXPECT_DOUBLE_EQ(a["final_m"]["noisy"].get<double>(), 2.0);
  EXPECT_DOUBLE_EQ(a["range"]["first_to_success"][1].get<double>(), 0.6);
  EXPECT_DOUBLE_EQ(a["range"]["neighbours"][0].get<double>(), 0.9);
  // b's expert has no success step: no unlock timing there.
  EXPECT_TRUE(m["tasks"]["b"]["unlock_time_error"].is_null());
  // Overall: random episodes end at M = 3 (a) and 2 (b).
  EXPECT_DOUBLE_EQ(m["overall"]["random_final_m"].get<double>(), 2.5);
  EXPECT_DOUBLE_EQ(m["overall"]["noisy_final_m"].get<double>(), 2.0);
  EXPECT_DOUBLE_EQ(m["overall"]["unlock_time_error"].get<double>(), 1.0 / 9.0);
}

// Two shared-scene tasks over two seeds, each expert trajectory also scored under the two
// other instructions of its scene (hand-computed ratios and accuracy).
std::vector<EpisodeSummary> SceneEpisodes() {
  std::vector<EpisodeSummary> out;
  const auto add = [&out](const std::string& task, Behaviour b, uint64_t seed,
                          const std::string& text, double ret) {
    EpisodeSummary e = Episode(task, b, ret, b == Behaviour::kExpert);
    e.seed = seed;
    e.text = text;
    out.push_back(e);
  };
  // s-open: matched 10 and 20 (mean 15); "shut" 6, 8 (mean 7); "press" 12, 4 (mean 8).
  add("s-open", Behaviour::kExpert, 1, "open", 10);
  add("s-open", Behaviour::kMismatched, 1, "shut", 6);
  add("s-open", Behaviour::kMismatched, 1, "press", 12);  // seed 1: a wrong instruction wins
  add("s-open", Behaviour::kExpert, 2, "open", 20);
  add("s-open", Behaviour::kMismatched, 2, "shut", 8);
  add("s-open", Behaviour::kMismatched, 2, "press", 4);
  // s-press: matched 10 (one seed); "open" 9 (ratio 0.9); a second seed errored.
  add("s-press", Behaviour::kExpert, 1, "press", 10);
  add("s-press", Behaviour::kMismatched, 1, "open", 9);
  add("s-press", Behaviour::kExpert, 2, "press", 30);
  out.back().error = "timeout";
  add("s-press", Behaviour::kMismatched, 2, "open", 1);
  // A task outside the shared scenes is ignored.
  add("single", Behaviour::kExpert, 1, "x", 1);
  add("single", Behaviour::kMismatched, 1, "y", 100);
  return out;
}

TEST(MetricsTest, InstructionMetricsOfSharedScenes) {
  const nlohmann::json m = InstructionMetrics(SceneEpisodes(), {"s-open", "s-press"});
  const nlohmann::json& open = m["tasks"]["s-open"];
  EXPECT_DOUBLE_EQ(open["matched_return"].get<double>(), 15.0);
  EXPECT_DOUBLE_EQ(open["mismatched_returns"]["shut"].get<double>(), 7.0);
  EXPECT_DOUBLE_EQ(open["mismatched_returns"]["press"].get<double>(), 8.0);
  EXPECT_DOUBLE_EQ(open["return_ratio"].get<double>(), 8.0 / 15.0);
  EXPECT_DOUBLE_EQ(open["accuracy"].get<double>(), 0.5);
  const nlohmann::json& press = m["tasks"]["s-press"];
  EXPECT_DOUBLE_EQ(press["return_ratio"].get<double>(), 0.5);  // (9 + 1) / 2 over 10
  EXPECT_DOUBLE_EQ(press["accuracy"].get<double>(), 1.0);      // seed 2's expert errored
  EXPECT_EQ(press["seeds"].get<int>(), 1);
  EXPECT_FALSE(m["tasks"].contains("single"));
  EXPECT_DOUBLE_EQ(m["instruction_return_ratio"].get<double>(), 8.0 / 15.0);
  EXPECT_DOUBLE_EQ(m["instruction_accuracy"].get<double>(), 2.0 / 3.0);
  // A task without mismatched episodes leaves the overall ratio unknown.
  const nlohmann::json none = InstructionMetrics(SceneEpisodes(), {"s-open", "single-less"});
  EXPECT_TRUE(none["instruction_return_ratio"].is_null());
  EXPECT_TRUE(InstructionMetrics({}, {})["instruction_accuracy"].is_null());
}

TEST(WriteReportTest, SharedSceneInstructionsGoIntoMetricsAndReport) {
  const fs::path dir =
      fs::temp_directory_path() / ("tevir_report_scene_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  ReportInput input;
  input.run = {{"command", "tevir-eval --tasks shared"}, {"model", "m"}, {"episodes", 2}};
  input.episodes = SceneEpisodes();
  input.scene_tasks = {"s-open", "s-press"};
  input.view_names = {"left", "top", "close"};
  const nlohmann::json m = WriteReport(dir.string(), input);
  EXPECT_DOUBLE_EQ(m["overall"]["instruction_return_ratio"].get<double>(), 8.0 / 15.0);
  EXPECT_DOUBLE_EQ(m["overall"]["instruction_accuracy"].get<double>(), 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(m["instruction"]["s-press"]["return_ratio"].get<double>(), 0.5);
  std::ifstream md(dir / "report.md");
  const std::string text((std::istreambuf_iterator<char>(md)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("## Instructions in the shared scenes"), std::string::npos);
  EXPECT_NE(text.find("| s-open | 15.0 |"), std::string::npos);
  std::ifstream html(dir / "report.html");
  const std::string page((std::istreambuf_iterator<char>(html)), std::istreambuf_iterator<char>());
  EXPECT_NE(page.find("Instructions in the shared scenes"), std::string::npos);
  fs::remove_all(dir);
}

TEST(WriteReportTest, WritesMetricsMarkdownHtmlAndPlots) {
  const fs::path dir = fs::temp_directory_path() / ("tevir_report_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  ReportInput input;
  input.run = {{"command", "tevir-eval --test"}, {"model", "m"}, {"episodes", 1}};
  input.episodes = Episodes();
  input.settings = {Perturbation{}, Perturbation{Perturbation::Kind::kNoise, 20, 0}};
  for (EpisodeSummary& e : input.episodes) {
    e.setting_returns = {e.ret, e.ret / 2};
    e.setting_voc = {0.5, 0.25};
  }
  TaskFigure figure;
  figure.task = "a";
  figure.plan.assign(8, std::vector<RgbImage>(3, RgbImage(64, 64)));
  figure.real.assign(8, {});
  figure.real[0] = figure.plan[0];
  figure.real_steps.assign(8, -1);
  figure.real_steps[0] = 0;
  input.figures = {figure};
  input.episodes[0].m = {1, 2, 3, 4};
  input.episodes[0].horizon = 4;
  input.episodes[0].success_step = 3;
  input.hand_probe = {{"r2_real", 0.9}, {"r2_plan", 0.4}};
  input.view_names = {"left", "top", "close"};
  const nlohmann::json m = WriteReport(dir.string(), input);
  EXPECT_DOUBLE_EQ(m["overall"]["hand_probe_r2_plan"].get<double>(), 0.4);
  EXPECT_TRUE(fs::exists(dir / "unlock.png"));
  for (const char* f : {"metrics.json", "report.md", "report.html", "rewards-a.png",
                        "rewards-b.png", "plan-a.png"}) {
    EXPECT_TRUE(fs::exists(dir / f)) << f;
  }
  std::ifstream in(dir / "metrics.json");
  const nlohmann::json file = nlohmann::json::parse(in);
  EXPECT_EQ(file["tasks"], m["tasks"]);
  EXPECT_DOUBLE_EQ(
      file["robustness"]["noise 20 dB"]["tasks"]["a"]["returns"]["expert"].get<double>(), 5.0);
  EXPECT_EQ(file["episodes"].size(), input.episodes.size());
  std::ifstream md(dir / "report.md");
  const std::string text((std::istreambuf_iterator<char>(md)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("| noise 20 dB |"), std::string::npos);
  EXPECT_NE(text.find("tevir-eval --test"), std::string::npos);
  EXPECT_NE(text.find("## Inside an episode"), std::string::npos);
  EXPECT_NE(text.find("hand probe R² 0.900"), std::string::npos);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace tevir::eval
