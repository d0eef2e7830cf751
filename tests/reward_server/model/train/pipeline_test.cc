#include "reward_server/model/train/pipeline.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "base/check.h"
#include "reward_server/core/projection.h"
#include "reward_server/model/bundle.h"
#include "reward_server/model/train/calibration.h"
#include "reward_server/model/train/expert_dataset.h"
#include "reward_server/model/train/projection_fit.h"
#include "reward_server/service/server_config.h"

namespace tevir {
namespace fs = std::filesystem;
namespace {

nlohmann::json ReadJson(const fs::path& p) {
  std::ifstream in(p);
  return nlohmann::json::parse(in);
}

double Mean(const std::vector<double>& v, size_t from, size_t to) {
  double s = 0;
  for (size_t i = from; i < to; ++i) s += v[i];
  return s / static_cast<double>(to - from);
}

// One tiny pipeline run shared by the tests (it collects its own small dataset with the sim).
class PipelineTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    ::setenv("TEVIR_SIM_BIN", TEVIR_SIM_BIN, 1);  // the collector the pipeline runs
    root_ = fs::temp_directory_path() / ("tevir_pipeline_" + std::to_string(::getpid()));
    fs::remove_all(root_);
    TrainConfig c = Tiny("first");
    std::ostringstream log;
    finished_ = RunPipeline(c, log);
    log_ = log.str();
  }
  static void TearDownTestSuite() { fs::remove_all(root_); }

  static TrainConfig Tiny(const std::string& name) {
    TrainConfig c = TrainConfig::Tiny();
    c.paraphrases = std::string(TEVIR_SOURCE_DIR) + "/models/text/paraphrases.json";
    c.work_dir = (root_ / name / "work").string();
    c.out_dir = (root_ / name / "bundle").string();
    if (name != "first") c.data_dir = (root_ / "first" / "work" / "dataset").string();
    return c;
  }

  static inline fs::path root_;
  static inline bool finished_ = false;
  static inline std::string log_;
};

// The tiny run goes through every stage and leaves a loadable bundle with its model card,
// loss curves, evaluation metrics of the shape and contact sheets.
TEST_F(PipelineTest, TinyRunProducesBundle) {
  ASSERT_TRUE(finished_) << log_;
  const fs::path out = root_ / "first" / "bundle";
  const auto bundle = ModelBundle::Load(out.string());
  EXPECT_EQ(bundle->horizon(), 8);
  EXPECT_EQ(bundle->text_classes(), (std::vector<std::string>{"drawer-open", "button-press"}));
  const nlohmann::json& training = bundle->manifest()["training"];
  EXPECT_EQ(training["data"]["episodes"], 4);
  EXPECT_EQ(training["recipe"]["seed"], 1);
  for (const char* f :
       {"README.md", "card/encoder-loss.png", "card/text-loss.png", "card/diffusion-loss.png",
        "card/metrics.json", "card/contact-drawer-open.png", "card/contact-button-press.png"}) {
    EXPECT_TRUE(fs::exists(out / f)) << f;
  }
  const nlohmann::json metrics = ReadJson(out / "card" / "metrics.json");
  for (const char* task : {"drawer-open", "button-press"}) {
    const nlohmann::json& m = metrics["tasks"][task];
    for (const char* key : {"model_cosine", "repeat_first_cosine", "mean_expert_cosine",
                            "model_psnr", "repeat_first_psnr", "mean_expert_psnr"}) {
      ASSERT_TRUE(m.contains(key)) << task << " " << key;
      EXPECT_TRUE(std::isfinite(m[key].get<double>())) << task << " " << key;
    }
    ASSERT_EQ(m["per_frame_cosine"].size(), 8u);
    EXPECT_NEAR(m["per_frame_cosine"][0].get<double>(), 1.0, 1e-5);  // frame 0 is the observation
    // Inside the episode: the offline pointer's timing and the similarity range per view.
    EXPECT_GE(m["unlock_time_error"].get<double>(), 0.0) << task;
    ASSERT_EQ(m["range"]["first_to_success"].size(), 3u) << task;
    for (size_t v = 0; v < 3; ++v) {
      EXPECT_LE(m["range"]["first_to_success"][v].get<double>(), 1.0 + 1e-6);
      EXPECT_LE(m["range"]["neighbours"][v].get<double>(), 1.0 + 1e-6);
    }
  }
  EXPECT_TRUE(metrics["overall"].contains("tasks_beating_both"));
  for (const char* key :
       {"unlock_time_error", "unlock_ratio_median", "random_final_m", "noisy_final_m",
        "hand_probe_r2_real", "hand_probe_r2_plan", "hand_probe_reencoded_r2_plan",
        "object_probe_r2_real", "object_probe_r2_plan"}) {
    EXPECT_TRUE(metrics["overall"].contains(key)) << key;
  }
  // The object probe samples the episodes the hand probe does (every task's joint moves), so
  // both are fitted, or both skipped for too few episodes with the rows found named.
  const nlohmann::json& object_probe = metrics["overall"]["object_probe"];
  EXPECT_EQ(object_probe.contains("skipped"), metrics["overall"]["hand_probe"].contains("skipped"))
      << object_probe;
  // The re-encoded plan probe has the hand probe's real rows and as many plan rows.
  const nlohmann::json& reencoded = metrics["overall"]["hand_probe_reencoded"];
  EXPECT_EQ(reencoded.contains("skipped"), metrics["overall"]["hand_probe"].contains("skipped"));
  if (!reencoded.contains("skipped")) {
    EXPECT_EQ(reencoded["plan_rows"], metrics["overall"]["hand_probe"]["plan_rows"]);
    EXPECT_EQ(reencoded["fit_rows"], metrics["overall"]["hand_probe"]["fit_rows"]);
  }
  if (object_probe.contains("skipped")) {
    EXPECT_EQ(object_probe["skipped"].get<std::string>().find("(0 to fit"), std::string::npos)
        << object_probe;
  } else {
    EXPECT_GT(object_probe["fit_rows"].get<int>(), 0);
  }
  EXPECT_TRUE(metrics["overall"]["unlock_time_error"].is_number());
  std::ifstream card(out / "README.md");
  const std::string text((std::istreambuf_iterator<char>(card)), {});
  EXPECT_NE(text.find("held-out PSNR"), std::string::npos);
  EXPECT_NE(text.find("| drawer-open |"), std::string::npos);
}

// The dataset the pipeline had tevir-sim collect lists its tasks in the order asked for, and
// a collection the sim refuses (an unknown task) is an error that says so.
TEST_F(PipelineTest, DatasetComesFromTheSimProgram) {
  ASSERT_TRUE(finished_) << log_;
  const fs::path data = root_ / "first" / "work" / "dataset";
  EXPECT_EQ(DatasetTasks(data.string()), (std::vector<std::string>{"drawer-open", "button-press"}));
  EXPECT_EQ(ReadJson(data / "dataset.json")["episodes"], 2);  // per task
  try {
    CollectWithSim({"no-such-task"}, 1, 0, 64, (root_ / "refused").string());
    ADD_FAILURE() << "an unknown task was collected";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("collect failed (exit status"), std::string::npos)
        << e.what();
  }
}

// Training lowers the losses of the autoencoder and of the video model.
TEST_F(PipelineTest, TinyTrainingLowersLoss) {
  ASSERT_TRUE(finished_) << log_;
  const fs::path work = root_ / "first" / "work";
  const auto enc = ReadJson(work / "encoder" / "state.json")["losses"].get<std::vector<double>>();
  ASSERT_EQ(enc.size(), 20u);
  EXPECT_LT(Mean(enc, 15, 20), Mean(enc, 0, 5));
  const auto vid = ReadJson(work / "diffusion" / "state.json")["losses"].get<std::vector<double>>();
  ASSERT_EQ(vid.size(), 30u);
  EXPECT_LT(Mean(vid, 20, 30), Mean(vid, 0, 10));
}

// Stopping part-way and rerunning resumes from the checkpoint and gives exactly the weights of
// the uninterrupted run.
TEST_F(PipelineTest, InterruptedRunResumesToTheSameModel) {
  ASSERT_TRUE(finished_) << log_;
  // A second uninterrupted run on the same data, and a third one stopped twice.
  TrainConfig straight = Tiny("straight");
  std::ostringstream log;
  ASSERT_TRUE(RunPipeline(straight, log)) << log.str();
  TrainConfig stopped = Tiny("stopped");
  stopped.stop_after_steps = 12;  // inside the encoder stage
  EXPECT_FALSE(RunPipeline(stopped, log));
  EXPECT_TRUE(fs::exists(fs::path(stopped.work_dir) / "encoder" / "state.json"));
  EXPECT_FALSE(fs::exists(fs::path(stopped.work_dir) / "encoder" / "done.json"));
  stopped.stop_after_steps = 20;  // the rest of the encoder, then 12 diffusion steps
  EXPECT_FALSE(RunPipeline(stopped, log));
  EXPECT_EQ(ReadJson(fs::path(stopped.work_dir) / "diffusion" / "state.json")["step"], 12);
  stopped.stop_after_steps = -1;
  ASSERT_TRUE(RunPipeline(stopped, log)) << log.str();
  EXPECT_NE(log.str().find("[diffusion] resuming at step 12"), std::string::npos) << log.str();

  const auto a = ModelBundle::Load(straight.out_dir);
  const auto b = ModelBundle::Load(stopped.out_dir);
  const MultiViewLatent& first = (*a->mean_expert("drawer-open"))[0];
  EXPECT_EQ((*b->mean_expert("drawer-open"))[0][1], first[1]);
  SampleOptions o = a->default_sampling();
  o.seed = 3;
  EXPECT_EQ(a->GeneratePlan(first, "Open a drawer.", o)[5][2],
            b->GeneratePlan(first, "Open a drawer.", o)[5][2]);
}

// A shared-scene task trains beside its single-scene skill: it speaks the skill's instruction,
// so it shares the skill's paraphrases and text class, and it keeps its own per-task entry.
TEST_F(PipelineTest, SharedSceneTaskSharesItsSkillsTextClass) {
  TrainConfig c = Tiny("shared");
  c.tasks = {"drawer-open", "desk-a-drawer-open"};
  c.data_dir.clear();  // its own small dataset, collected by tevir-sim
  c.episodes = 1;
  std::ostringstream log;
  ASSERT_TRUE(RunPipeline(c, log)) << log.str();
  const auto bundle = ModelBundle::Load(c.out_dir);
  EXPECT_EQ(bundle->text_classes(), (std::vector<std::string>{"drawer-open"}));
  const nlohmann::json& tasks = bundle->manifest()["tasks"];
  EXPECT_EQ(tasks["desk-a-drawer-open"]["text"], "Open a drawer.");
  EXPECT_EQ(tasks["drawer-open"]["text"], "Open a drawer.");
  EXPECT_NE(bundle->mean_expert("desk-a-drawer-open"), nullptr);
  const nlohmann::json metrics = ReadJson(fs::path(c.out_dir) / "card" / "metrics.json");
  EXPECT_TRUE(metrics["tasks"].contains("desk-a-drawer-open"));
}

// Calibration suggests a θ per task from expert episodes, within the cosine range, and writes
// a tasks block the server's config reader accepts.
// tevir-train distill adds a fast encoder to a finished bundle: an interrupted run resumes,
// the manifest records its sizes and held-out agreement, the bundle loads with it, and the
// work folder refuses another distillation.
TEST_F(PipelineTest, DistillAddsAFastEncoder) {
  ASSERT_TRUE(finished_) << log_;
  const fs::path bundle_dir = root_ / "distill" / "bundle";
  fs::create_directories(bundle_dir.parent_path());
  fs::copy(root_ / "first" / "bundle", bundle_dir, fs::copy_options::recursive);
  DistillConfig d;
  d.bundle_dir = bundle_dir.string();
  d.work_dir = (root_ / "distill" / "work").string();
  d.data_dir = (root_ / "first" / "work" / "dataset").string();
  d.channels = 4;
  d.steps = 12;
  d.batch = 4;
  d.stride = 4;
  d.checkpoint_every = 4;
  d.log_every = 4;
  d.stop_after_steps = 5;
  std::ostringstream log;
  EXPECT_FALSE(RunDistill(d, log)) << log.str();
  EXPECT_FALSE(ModelBundle::Load(bundle_dir.string())->has_fast_encoder());
  d.stop_after_steps = -1;
  ASSERT_TRUE(RunDistill(d, log)) << log.str();
  EXPECT_NE(log.str().find("resuming at step 5"), std::string::npos) << log.str();
  const auto bundle = ModelBundle::Load(bundle_dir.string());
  ASSERT_TRUE(bundle->has_fast_encoder());
  const nlohmann::json& fe = bundle->manifest()["fast_encoder"];
  EXPECT_EQ(fe["channels"], 4);
  EXPECT_EQ(fe["distill"]["steps"], 12);
  const double agreement = fe["heldout"]["code_agreement"].get<double>();
  EXPECT_GE(agreement, 0.0);
  EXPECT_LE(agreement, 1.0);
  EXPECT_GT(fe["heldout"]["images"].get<int>(), 0);
  EXPECT_LT(fe["mflop_per_image"].get<double>(), fe["teacher_mflop_per_image"].get<double>());
  const std::vector<RgbImage> frames =
      LoadFrames(ListExpertDataset(d.data_dir, {"drawer-open"}).front(), bundle->views(), 1000);
  std::vector<const RgbImage*> views;
  for (const RgbImage& im : frames) views.push_back(&im);
  EXPECT_EQ(bundle->EncodeViews(views, ModelBundle::Encoder::kFast).size(), 3u);
  // The model card says what was added, once, however often the command runs.
  ASSERT_TRUE(RunDistill(d, log)) << log.str();
  std::ifstream in(bundle_dir / "README.md");
  const std::string card((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string heading = "## Fast encoder (tevir-train distill)";
  ASSERT_NE(card.find(heading), std::string::npos) << card;
  EXPECT_EQ(card.find(heading), card.rfind(heading)) << card;
  DistillConfig other = d;
  other.channels = 6;
  EXPECT_THROW(RunDistill(other, log), InvalidArgument);
}

TEST_F(PipelineTest, CalibrationWritesServerTasks) {
  ASSERT_TRUE(finished_) << log_;
  CalibrationOptions o;
  o.bundle_dir = (root_ / "first" / "bundle").string();
  o.out_dir = (root_ / "calibration").string();
  o.data_dir = (root_ / "first" / "work" / "dataset").string();
  o.episodes = 2;
  std::ostringstream log;
  const nlohmann::json c = CalibrateTheta(o, log);
  for (const char* task : {"drawer-open", "button-press"}) {
    const nlohmann::json& t = c["tasks"][task];
    EXPECT_EQ(t["episodes"], 2);
    const double theta = t["theta"].get<double>();
    EXPECT_GT(theta, -1.0);
    EXPECT_LE(theta, 1.0);
    EXPECT_LE(theta, t["reach_p10"].get<double>());
    if (t["separable"].get<bool>()) {
      EXPECT_GT(theta, t["max_start"].get<double>());
    }
    // θ_h: one per plan frame; each middle frame's lies below every episode's reach of it by
    // the margin, and at or below the median of what the expert had reached by its key frame.
    const auto frames = t["theta_frames"].get<std::vector<double>>();
    ASSERT_EQ(frames.size(), 8u);
    const auto reach = t["frame_reach"].get<std::vector<std::vector<double>>>();
    const auto at_key = t["frame_at_key"].get<std::vector<std::vector<double>>>();
    for (size_t h = 1; h + 1 < frames.size(); ++h) {
      ASSERT_EQ(reach[h].size(), 2u);
      for (double r : reach[h]) EXPECT_LE(frames[h], r - o.reach_margin + 1e-12) << h;
      EXPECT_LE(frames[h], 0.5 * (at_key[h][0] + at_key[h][1]) + 1e-12) << h;
    }
    EXPECT_DOUBLE_EQ(frames[0], frames[1]);
  }
  // The block, appended to a server config with the learned models, is read back.
  std::ifstream block(root_ / "calibration" / "tasks.yaml");
  const fs::path config_path = root_ / "calibration" / "server.yaml";
  std::ofstream(config_path) << "bundle: ../first/bundle\nencoder: {kind: vq}\n"
                             << "plan_source: {kind: diffusion}\n"
                             << block.rdbuf();
  const ServerConfig config = LoadServerConfig(config_path.string());
  EXPECT_NEAR(config.ParamsFor("drawer-open").theta, c["tasks"]["drawer-open"]["theta"], 1e-4);
  ASSERT_EQ(config.ParamsFor("drawer-open").theta_frames.size(), 8u);
  EXPECT_NEAR(config.ParamsFor("drawer-open").theta_frames[3],
              c["tasks"]["drawer-open"]["theta_frames"][3].get<double>(), 1e-4);
}

// With --weights the calibration measures σ with those view weights: one view weighted alone
// gives other θ than equal weights, and tasks.yaml carries the weights (equal ones too), which the
// server reads back; --success-gap moves the success term's θ up the gap. A view left out, a view
// the bundle lacks, or all weights 0 are refused. The shipped bundle, since the tiny one's plans
// repeat the first frame (every σ is 1 whatever the weights).
TEST_F(PipelineTest, CalibrationWithViewWeights) {
  ASSERT_TRUE(finished_) << log_;
  CalibrationOptions o;
  o.bundle_dir = std::string(TEVIR_SOURCE_DIR) + "/models/default";
  o.ddim_steps = 2;
  o.data_dir = (root_ / "first" / "work" / "dataset").string();
  o.tasks = {"drawer-open"};
  o.episodes = 2;
  std::ostringstream log;
  o.out_dir = (root_ / "calibration-equal").string();
  const nlohmann::json equal = CalibrateTheta(o, log);
  EXPECT_EQ(equal["weights"]["left"], 1.0);
  EXPECT_EQ(equal["weights"]["close"], 1.0);
  {
    // Equal weights are written out too: without them the server would test these θ with the
    // paper's drawer-open weights (0.5, 0.2, 0.7).
    std::ifstream equal_block(root_ / "calibration-equal" / "tasks.yaml");
    const fs::path equal_config = root_ / "calibration-equal" / "server.yaml";
    std::ofstream(equal_config) << "bundle: " << o.bundle_dir << "\nencoder: {kind: vq}\n"
                                << "plan_source: {kind: diffusion}\n"
                                << equal_block.rdbuf();
    EXPECT_EQ(LoadServerConfig(equal_config.string()).WeightsFor("drawer-open"),
              (std::vector<double>{1.0, 1.0, 1.0}));
  }
  o.out_dir = (root_ / "calibration-top").string();
  o.weights = ParseViewWeights("left=0,top=1,close=0");
  const nlohmann::json top = CalibrateTheta(o, log);
  EXPECT_EQ(top["weights"]["top"], 1.0);
  EXPECT_EQ(top["weights"]["left"], 0.0);
  EXPECT_NE(top["tasks"]["drawer-open"]["max_start"].get<double>(),
            equal["tasks"]["drawer-open"]["max_start"].get<double>());
  std::ifstream block(root_ / "calibration-top" / "tasks.yaml");
  const fs::path config_path = root_ / "calibration-top" / "server.yaml";
  std::ofstream(config_path) << "bundle: " << o.bundle_dir << "\nencoder: {kind: vq}\n"
                             << "plan_source: {kind: diffusion}\n"
                             << block.rdbuf();
  const ServerConfig config = LoadServerConfig(config_path.string());
  EXPECT_EQ(config.WeightsFor("drawer-open"), (std::vector<double>{0.0, 1.0, 0.0}));
  EXPECT_NEAR(config.ParamsFor("drawer-open").theta_frames.back(),
              top["tasks"]["drawer-open"]["theta_frames"].back().get<double>(), 1e-4);
  // --success-gap moves θ_7 up the gap from the start to the final frame's reach.
  const nlohmann::json& t = top["tasks"]["drawer-open"];
  std::vector<double> final_reach = t["frame_reach"][7].get<std::vector<double>>();
  std::sort(final_reach.begin(), final_reach.end());
  const double low = final_reach[0] + 0.1 * (final_reach[1] - final_reach[0]);  // p10 of two
  const double start = t["max_start"].get<double>();
  ASSERT_LT(start, low);
  EXPECT_NEAR(t["theta_frames"][7].get<double>(), start + 0.5 * (low - start), 1e-9);
  o.success_gap = 0.9;
  o.out_dir = (root_ / "calibration-top-strict").string();
  const nlohmann::json strict = CalibrateTheta(o, log);
  EXPECT_NEAR(strict["tasks"]["drawer-open"]["theta_frames"][7].get<double>(),
              start + 0.9 * (low - start), 1e-9);
  EXPECT_EQ(strict["tasks"]["drawer-open"]["theta_frames"][3], t["theta_frames"][3]);
  o.success_gap = 1.0;
  EXPECT_THROW(CalibrateTheta(o, log), InvalidArgument);
  o.success_gap = 0.5;
  o.weights = {{"left", 1.0}, {"top", 1.0}};
  EXPECT_THROW(CalibrateTheta(o, log), InvalidArgument);
  o.weights = {{"left", 1.0}, {"top", 1.0}, {"close", 1.0}, {"wrist", 1.0}};
  EXPECT_THROW(CalibrateTheta(o, log), InvalidArgument);
  o.weights = {{"left", 0.0}, {"top", 0.0}, {"close", 0.0}};
  EXPECT_THROW(CalibrateTheta(o, log), InvalidArgument);
}

// --weights reads view=weight items; anything else is refused with the item named.
TEST(CalibrationWeightsTest, ParsesViewEqualsWeight) {
  EXPECT_TRUE(ParseViewWeights("").empty());
  const auto w = ParseViewWeights("left=0,top=1.5,,close=2");
  EXPECT_EQ(w, (std::map<std::string, double>{{"left", 0.0}, {"top", 1.5}, {"close", 2.0}}));
  for (const char* bad : {"top", "top=", "=1", "top=x", "top=1x", "top=1,top=2"}) {
    EXPECT_THROW(ParseViewWeights(bad), InvalidArgument) << bad;
  }
}

// `tevir-train project` fits a phase projection on the dataset's expert episodes, and a
// calibration with it writes tasks a server reads back with the map in place.
TEST_F(PipelineTest, PhaseProjectionFitsAndCalibrates) {
  ASSERT_TRUE(finished_) << log_;
  ProjectionFitOptions p;
  p.bundle_dir = (root_ / "first" / "bundle").string();
  p.data_dir = (root_ / "first" / "work" / "dataset").string();
  p.out_path = (root_ / "phase.proj").string();
  p.episodes = 2;
  p.fit.dims = 4;
  std::ostringstream log;
  const nlohmann::json r = FitProjectionFromData(p, log);
  EXPECT_EQ(r["dims"], 4);
  EXPECT_GE(r["episodes"].get<int>(), 2);
  const auto projection = LoadProjection(p.out_path);
  EXPECT_EQ(projection->views, (std::vector<std::string>{"left", "top", "close"}));
  EXPECT_EQ(projection->rows(), 4);
  EXPECT_NE(projection->note.find("phase discriminant"), std::string::npos);
  // The same data fits the same file (closed form, deterministic).
  std::string first, second;
  {
    std::ifstream in(p.out_path, std::ios::binary);
    first.assign(std::istreambuf_iterator<char>(in), {});
  }
  FitProjectionFromData(p, log);
  {
    std::ifstream in(p.out_path, std::ios::binary);
    second.assign(std::istreambuf_iterator<char>(in), {});
  }
  EXPECT_EQ(first, second);

  CalibrationOptions o;
  o.bundle_dir = p.bundle_dir;
  o.out_dir = (root_ / "calibration-projected").string();
  o.data_dir = p.data_dir;
  o.episodes = 2;
  o.centred = true;
  o.projection = p.out_path;
  const nlohmann::json c = CalibrateTheta(o, log);
  EXPECT_EQ(c["projection"], fs::absolute(p.out_path).lexically_normal().string());
  std::ifstream block(root_ / "calibration-projected" / "tasks.yaml");
  const fs::path config_path = root_ / "calibration-projected" / "server.yaml";
  std::ofstream(config_path) << "bundle: ../first/bundle\nencoder: {kind: vq}\n"
                             << "plan_source: {kind: diffusion}\n"
                             << block.rdbuf();
  const ServerConfig config = LoadServerConfig(config_path.string());
  const RewardParams params = config.ParamsFor("drawer-open");
  EXPECT_TRUE(params.centred);
  ASSERT_NE(params.projection, nullptr);
  EXPECT_EQ(params.projection->rows(), 4);
  EXPECT_EQ(params.projection->cols(), projection->cols());

  // A projection for other views is refused with the file named.
  LatentProjection other = *projection;
  other.views = {"left", "top", "side"};
  SaveProjection(other, (root_ / "other.proj").string());
  o.projection = (root_ / "other.proj").string();
  EXPECT_THROW(CalibrateTheta(o, log), InvalidArgument);
}

// A work folder remembers its recipe: resuming with other options is refused.
// The encoder's state-metric term (model v3): the frame states it reads from episode.json, the
// cosine it asks of two frames, a tiny run with it on, and the recipes it leaves unchanged.
TEST(PairTargetTest, FallsWithProgressAndHandDistance) {
  const FrameState a{{0.0, 0.6, 0.2}, 0.0};
  const FrameState b{{0.0, 0.6, 0.5}, 1.0};
  EXPECT_DOUBLE_EQ(PairTarget(a, a, 0.3, 0.5), 1.0);
  EXPECT_NEAR(PairTarget(a, b, 0.3, 0.5), 1.0 - 0.3 - 0.5 * 0.3, 1e-12);
  EXPECT_NEAR(PairTarget(a, b, 0.0, 0.5), 1.0 - 0.15, 1e-12);
  EXPECT_DOUBLE_EQ(PairTarget(a, b, 3.0, 5.0), -1.0);  // never below −1
}

TEST_F(PipelineTest, EpisodeStatesHoldTheHandAndTheObjectsProgress) {
  ASSERT_TRUE(finished_) << log_;
  const fs::path data = root_ / "first" / "work" / "dataset";
  for (const ExpertEpisode& e : ListExpertDataset(data.string(), {"drawer-open"})) {
    ASSERT_GE(e.success_step, 1);
    const auto states = EpisodeStates(e);
    const auto hand = LoadHandTrajectory(e);
    const auto joint = LoadJointTrajectory(e);
    ASSERT_EQ(states.size(), hand.size());
    ASSERT_EQ(states.size(), joint.size());
    const double travel = joint[static_cast<size_t>(e.success_step)] - joint[0];
    ASSERT_GT(std::abs(travel), 1e-6);
    for (size_t t = 0; t < states.size(); ++t) {
      EXPECT_EQ(states[t].hand, hand[t]);
      EXPECT_NEAR(states[t].progress, std::clamp((joint[t] - joint[0]) / travel, 0.0, 1.0), 1e-12);
    }
    EXPECT_DOUBLE_EQ(states[0].progress, 0.0);
    EXPECT_DOUBLE_EQ(states[static_cast<size_t>(e.success_step)].progress, 1.0);
  }
}

TEST_F(PipelineTest, PairTermTrainsAndIsRecordedOnlyWhenOn) {
  ASSERT_TRUE(finished_) << log_;
  TrainConfig c = Tiny("pairs");
  c.vq_pair_weight = 1.0;
  c.vq_pair_groups = 2;  // two groups of 4 frames in the tiny batch of 8
  std::ostringstream log;
  ASSERT_TRUE(RunPipeline(c, log)) << log.str();
  const nlohmann::json done = ReadJson(fs::path(c.work_dir) / "encoder" / "done.json");
  ASSERT_TRUE(done["pair_loss"].is_object()) << done.dump();
  EXPECT_GT(done["pair_loss"]["first"].get<double>(), 0.0);
  EXPECT_TRUE(std::isfinite(done["pair_loss"]["last_100_mean"].get<double>()));
  EXPECT_NE(log.str().find("pair term"), std::string::npos) << log.str();
  EXPECT_EQ(ReadJson(fs::path(c.work_dir) / "recipe.json")["encoder"]["pair"]["weight"], 1.0);
  EXPECT_NE(ModelBundle::Load(c.out_dir), nullptr);
  // Off, the recipes stay as they were; v3 is v2 with the term and the wander frames on.
  EXPECT_FALSE(TrainConfig::V2().Recipe()["encoder"].contains("pair"));
  EXPECT_FALSE(TrainConfig::V2().Recipe().contains("wander"));
  nlohmann::json v3 = TrainConfig::V3().Recipe();
  EXPECT_EQ(v3["encoder"]["pair"]["weight"], 1.0);
  EXPECT_EQ(v3["wander"], 60);
  v3["encoder"].erase("pair");
  v3.erase("wander");
  EXPECT_EQ(v3, TrainConfig::V2().Recipe());
  EXPECT_FALSE(TrainConfig::V3().Recipe().contains("undone"));
  TrainConfig undone = TrainConfig::V3();
  undone.collect_undone = 60;
  EXPECT_EQ(undone.Recipe()["undone"]["frames"], 60);
  EXPECT_EQ(undone.Recipe()["undone"]["spread"], 0.15);
  undone.collect_undone_spread = 0;
  EXPECT_THROW(undone.Validate(), InvalidArgument);
  undone.collect_undone_spread = 0.05;
  undone.collect_undone = -1;
  EXPECT_THROW(undone.Validate(), InvalidArgument);
  TrainConfig bad = Tiny("bad-pairs");
  bad.vq_pair_weight = 1.0;
  bad.vq_pair_groups = 3;  // 8 frames do not split into 3 groups
  EXPECT_THROW(bad.Validate(), InvalidArgument);
  bad.vq_pair_groups = 8;  // groups of one frame hold no pair
  EXPECT_THROW(bad.Validate(), InvalidArgument);
  bad.vq_pair_groups = 2;
  bad.vq_pair_hand = -1;
  EXPECT_THROW(bad.Validate(), InvalidArgument);
}

TEST_F(PipelineTest, RefusesAnotherRecipe) {
  ASSERT_TRUE(finished_) << log_;
  TrainConfig other = Tiny("first");
  other.seed = 2;
  std::ostringstream log;
  try {
    RunPipeline(other, log);
    FAIL() << "another recipe accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("another recipe"), std::string::npos) << e.what();
  }
  TrainConfig bad = Tiny("bad");
  bad.tasks = {"no-such-task"};
  EXPECT_THROW(RunPipeline(bad, log), InvalidArgument);
}

}  // namespace
}  // namespace tevir
