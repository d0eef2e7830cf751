#include "reward_server/service/server_config.h"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "base/check.h"

namespace tevir {
namespace {

namespace fs = std::filesystem;

std::string WriteConfig(const std::string& name, const std::string& text) {
  const fs::path dir = fs::temp_directory_path() / ("tevir_cfg_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path p = dir / name;
  std::ofstream(p) << text;
  return p.string();
}

// The paper's per-task θ and view weights are the defaults.
TEST(ServerConfigTest, PaperDefaults) {
  ServerConfig c;
  EXPECT_DOUBLE_EQ(c.ParamsFor("door-close").theta, 0.9);
  EXPECT_EQ(c.WeightsFor("drawer-open"), (std::vector<double>{0.5, 0.2, 0.7}));
  EXPECT_EQ(c.WeightsFor("unknown-task"), (std::vector<double>{1.0, 1.0, 1.0}));
  EXPECT_DOUBLE_EQ(c.ParamsFor("unknown-task").alpha, 0.125);
}

// The learned models: encoder "vq" and plan source "diffusion" with a bundle path relative to
// the file, sampler overrides; diffusion without vq, or vq without a bundle, are refused.
TEST(ServerConfigTest, LoadsLearnedModelKeys) {
  const std::string path = WriteConfig("learned.yaml", R"(
bundle: ../models/default
encoder: {kind: vq}
plan_source: {kind: diffusion, ddim_steps: 10, guidance: 1.5}
)");
  const ServerConfig c = LoadServerConfig(path);
  EXPECT_EQ(c.encoder, "vq");
  EXPECT_EQ(c.plan_source, "diffusion");
  EXPECT_EQ(c.ddim_steps, 10);
  EXPECT_DOUBLE_EQ(c.guidance, 1.5);
  EXPECT_EQ(c.bundle, (fs::path(path).parent_path().parent_path() / "models/default").string());
  EXPECT_FALSE(c.continuous_encoder);
  EXPECT_TRUE(
      LoadServerConfig(
          WriteConfig("ze.yaml",
                      "bundle: b\nplan_source: {kind: diffusion}\nencoder: {kind: vq, continuous: "
                      "true}\n"))
          .continuous_encoder);
  const auto refusal = [](const std::string& name, const std::string& text) {
    try {
      LoadServerConfig(WriteConfig(name, text));
    } catch (const InvalidArgument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(refusal("zefast.yaml",
                    "bundle: b\nplan_source: {kind: diffusion}\nencoder: {kind: vq, continuous: "
                    "true, fast: true}\n")
                .find("exclude each other"),
            std::string::npos);
  EXPECT_NE(refusal("zepix.yaml", "encoder: {continuous: true}\n").find("needs encoder kind 'vq'"),
            std::string::npos);
  EXPECT_THROW(LoadServerConfig(WriteConfig("nobundle.yaml", "encoder: {kind: vq}\n")),
               InvalidArgument);
  EXPECT_THROW(
      LoadServerConfig(WriteConfig("pixdiff.yaml", "bundle: b\nplan_source: {kind: diffusion}\n")),
      InvalidArgument);
}

// A YAML file overrides keys; relative demo paths resolve against the file's folder.
TEST(ServerConfigTest, LoadsYaml) {
  const std::string path = WriteConfig("ok.yaml", R"(
server_id: s1
dds: {domain_id: 7, tag: t}
workers: 3
plan_source: {kind: demo, horizon: 4, demos: {default: demos/any, door-open: /abs/door}}
limits: {task_wait_s: 0.5}
tasks:
  door-open: {theta: 0.5, weights: {top: 2.0}}
  my-task: {alpha: 0.3, theta_frames: [0.9, 0.9, 0.95, 0.8], centred: true}
)");
  const ServerConfig c = LoadServerConfig(path);
  EXPECT_EQ(c.server_id, "s1");
  EXPECT_EQ(c.dds.domain_id, 7u);
  EXPECT_EQ(c.dds.tag, "t");
  EXPECT_EQ(c.workers, 3);
  EXPECT_EQ(c.horizon, 4);
  EXPECT_EQ(c.demos.at(""), (fs::path(path).parent_path() / "demos/any").string());
  EXPECT_EQ(c.demos.at("door-open"), "/abs/door");
  EXPECT_DOUBLE_EQ(c.task_wait_s, 0.5);
  EXPECT_DOUBLE_EQ(c.ParamsFor("door-open").theta, 0.5);
  EXPECT_EQ(c.WeightsFor("door-open"), (std::vector<double>{0.3, 2.0, 0.5}));
  EXPECT_DOUBLE_EQ(c.ParamsFor("my-task").alpha, 0.3);
  EXPECT_EQ(c.ParamsFor("my-task").theta_frames, (std::vector<double>{0.9, 0.9, 0.95, 0.8}));
  EXPECT_DOUBLE_EQ(c.ParamsFor("my-task").ThetaAt(3), 0.8);
  EXPECT_TRUE(c.ParamsFor("door-open").theta_frames.empty());
  EXPECT_TRUE(c.ParamsFor("my-task").centred);
  EXPECT_FALSE(c.ParamsFor("door-open").centred);
}

// `projection` names a .proj file read relative to the config's folder; `unlock_ahead` is a
// flag. A missing file or one for other views is refused with the task named.
TEST(ServerConfigTest, LoadsProjectionAndUnlockAhead) {
  const std::string demos = "plan_source: {demos: {default: d}}\n";
  LatentProjection p;
  p.views = {"left", "top", "close"};
  p.maps.assign(3, Eigen::MatrixXf::Identity(2, 4));
  SaveProjection(p, (fs::path(WriteConfig("dummy", "")).parent_path() / "views3.proj").string());
  const ServerConfig c = LoadServerConfig(WriteConfig(
      "projected.yaml",
      demos + "tasks: {a: {projection: views3.proj, unlock_ahead: true, success_theta: 0.66},\n"
              "        b: {theta: 0.5},\n"
              "        c: {projection: ./views3.proj}}\n"));
  ASSERT_NE(c.ParamsFor("a").projection, nullptr);
  EXPECT_EQ(c.ParamsFor("a").projection->rows(), 2);
  EXPECT_TRUE(c.ParamsFor("a").unlock_ahead);
  EXPECT_EQ(c.ParamsFor("b").projection, nullptr);
  EXPECT_FALSE(c.ParamsFor("b").unlock_ahead);
  EXPECT_EQ(c.ParamsFor("a").success_theta, std::optional<double>(0.66));
  EXPECT_FALSE(c.ParamsFor("b").success_theta.has_value());
  // Tasks naming the same file (by any spelling of its path) share one copy of it.
  EXPECT_EQ(c.ParamsFor("c").projection, c.ParamsFor("a").projection);

  auto message = [&](const std::string& name, const std::string& text) {
    try {
      LoadServerConfig(WriteConfig(name, demos + text));
    } catch (const InvalidArgument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(message("noproj.yaml", "tasks: {a: {projection: missing.proj}}\n")
                .find("tasks.a.projection: cannot read projection"),
            std::string::npos);
  p.views = {"left", "top", "side"};
  SaveProjection(p, (fs::path(WriteConfig("dummy", "")).parent_path() / "side.proj").string());
  EXPECT_NE(message("sideproj.yaml", "tasks: {a: {projection: side.proj}}\n")
                .find("is for other views than the reward's"),
            std::string::npos);
  EXPECT_NE(message("ahead.yaml", "tasks: {a: {unlock_ahead: maybe}}\n").find("unlock_ahead"),
            std::string::npos);
  EXPECT_NE(message("success.yaml", "tasks: {a: {success_theta: high}}\n").find("success_theta"),
            std::string::npos);
  EXPECT_NE(message("from.yaml", "tasks: {a: {between_from: sideways}}\n")
                .find("tasks.a.between_from must be \"plan\" or \"reached\""),
            std::string::npos);
  const ServerConfig reached = LoadServerConfig(WriteConfig(
      "reached.yaml", demos + "tasks: {a: {progress_between: true, between_from: reached}}\n"));
  EXPECT_TRUE(reached.ParamsFor("a").progress_between);
  EXPECT_EQ(reached.ParamsFor("a").between_from, RewardParams::BetweenFrom::kReached);
  EXPECT_EQ(reached.ParamsFor("b").between_from, RewardParams::BetweenFrom::kPlan);
  const ServerConfig pointer = LoadServerConfig(
      WriteConfig("pointer.yaml", demos + "tasks: {a: {progress_from: pointer}}\n"));
  EXPECT_EQ(pointer.ParamsFor("a").progress_from, RewardParams::ProgressFrom::kPointer);
  EXPECT_EQ(pointer.ParamsFor("b").progress_from, RewardParams::ProgressFrom::kArgmax);
  EXPECT_NE(message("pfrom.yaml", "tasks: {a: {progress_from: hstar}}\n")
                .find("tasks.a.progress_from must be \"argmax\" or \"pointer\""),
            std::string::npos);
  const ServerConfig farthest =
      LoadServerConfig(WriteConfig("farthest.yaml", demos + "tasks: {a: {dist_to: farthest}}\n"));
  EXPECT_EQ(farthest.ParamsFor("a").dist_to, RewardParams::DistTo::kFarthest);
  EXPECT_EQ(farthest.ParamsFor("b").dist_to, RewardParams::DistTo::kArgmax);
  EXPECT_NE(message("dto.yaml", "tasks: {a: {dist_to: last}}\n")
                .find("tasks.a.dist_to must be \"argmax\" or \"farthest\""),
            std::string::npos);
  EXPECT_NE(message("pboth.yaml", "tasks: {a: {progress_from: pointer, progress_between: true}}\n")
                .find("progress_between needs progress_from: argmax"),
            std::string::npos);
}

// Typos and bad values are errors that name the file and the key.
TEST(ServerConfigTest, RejectsTyposAndBadValues) {
  auto message = [](const std::string& name, const std::string& text) {
    try {
      LoadServerConfig(WriteConfig(name, text));
    } catch (const InvalidArgument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  const std::string demos = "plan_source: {demos: {default: d}}\n";
  EXPECT_NE(message("typo.yaml", demos + "wrokers: 2\n").find("unknown key 'wrokers'"),
            std::string::npos);
  EXPECT_NE(message("workers.yaml", demos + "workers: 0\n").find("workers"), std::string::npos);
  EXPECT_NE(message("nodemo.yaml", "workers: 1\n").find("demos"), std::string::npos);
  EXPECT_NE(message("alpha.yaml", demos + "tasks: {x: {alpha: -1}}\n").find("task 'x'"),
            std::string::npos);
  EXPECT_NE(message("type.yaml", demos + "workers: many\n").find("bad value for 'workers'"),
            std::string::npos);
  EXPECT_NE(message("empty.yaml", "").find("demos"), std::string::npos);
  // θ_h needs one value per plan frame (horizon 8 by default).
  EXPECT_NE(message("frames.yaml", demos + "tasks: {x: {theta_frames: [0.9, 0.9]}}\n")
                .find("theta_frames has 2 values, horizon is 8"),
            std::string::npos);
  // The batches (issue 17): read, and refused out of range.
  const ServerConfig batched = LoadServerConfig(
      WriteConfig("batch.yaml", demos + "plan_batch: 4\nencode_batch: 16\nencode_wait_us: 200\n"));
  EXPECT_EQ(batched.plan_batch, 4);
  EXPECT_EQ(batched.encode_batch, 16);
  EXPECT_EQ(batched.encode_wait_us, 200);
  EXPECT_NE(message("pb.yaml", demos + "plan_batch: 0\n").find("plan_batch must be in [1, 64]"),
            std::string::npos);
  EXPECT_NE(message("eb.yaml", demos + "encode_batch: 1000\n").find("encode_batch"),
            std::string::npos);
  EXPECT_NE(message("ew.yaml", demos + "encode_wait_us: -1\n").find("encode_wait_us"),
            std::string::npos);
  EXPECT_EQ(LoadServerConfig(WriteConfig("nice.yaml", demos + "plan_nice: 5\n")).plan_nice, 5);
  EXPECT_NE(message("pn.yaml", demos + "plan_nice: 20\n").find("plan_nice must be in [0, 19]"),
            std::string::npos);
  EXPECT_THROW(LoadServerConfig("/nonexistent/tevir.yaml"), InvalidArgument);
}

}  // namespace
}  // namespace tevir
