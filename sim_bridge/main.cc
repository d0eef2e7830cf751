// tevir-sim: the MuJoCo 2.2 sim bridge.
//
//   tevir-sim serve [--envs N] [--prefix P] [--domain D] [--tag T]   DDS peer (Reset/Action in)
//   tevir-sim collect --out DIR [--tasks all|a,b] [--episodes 30]     expert dataset
//   tevir-sim eval --task NAME --policy expert|random|noisy --episodes N --first-seed S [--json]
//   tevir-sim bench [--json]                                          observations per second
//   tevir-sim contact-sheet --out FILE.png                            all tasks, reset and success

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <iostream>
#include <sstream>
#include <thread>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "base/check.h"
#include "idl/stop_signals.h"
#include "sim_bridge/bench.h"
#include "sim_bridge/bridge_node.h"
#include "sim_bridge/collector.h"
#include "sim_bridge/contact_sheet.h"
#include "sim_bridge/evaluate.h"
#include "sim_bridge/sim_env.h"
#include "sim_bridge/tasks/task.h"

namespace {

using namespace tevir::sim;

std::vector<std::string> ParseTasks(const std::string& spec) { return ParseTaskList(spec); }

int Serve(const BridgeConfig& config) {
  BridgeNode node(config);
  const tevir::StopSignals signals([&node] { node.Stop(); });
  node.Run();
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"tevir-sim: Meta-World-like tasks in MuJoCo 2.2, rendered headless through EGL"};
  app.require_subcommand(1);

  BridgeConfig bridge;
  CLI::App* serve = app.add_subcommand("serve", "serve environments over DDS");
  serve->add_option("--envs", bridge.envs, "environment instances in this process");
  serve->add_option("--prefix", bridge.prefix, "source names are PREFIX/0 .. PREFIX/N-1");
  serve->add_option("--domain", bridge.dds.domain_id, "DDS domain id");
  serve->add_option("--tag", bridge.dds.tag, "DDS discovery tag");
  serve->add_option("--interface", bridge.dds.interface, "network interface (default lo)");
  serve->add_option("--keystore", bridge.dds.keystore, "DDS Security keystore (docs/security.md)");
  serve->add_option("--enclave", bridge.dds.enclave, "this bridge's enclave in the keystore");
  serve->add_option("--size", bridge.image_size, "view size in pixels");
  serve->add_option("--max-steps", bridge.sim.max_steps, "steps per episode");
  serve->add_option("--action-repeat", bridge.sim.action_repeat, "env steps per action");

  CollectOptions collect;
  std::string collect_tasks = "all";
  CLI::App* col = app.add_subcommand("collect", "write an expert dataset (docs/dataset.md)");
  col->add_option("--out", collect.out_dir, "dataset folder")->required();
  col->add_option("--tasks", collect_tasks, "all, or a comma-separated list");
  col->add_option("--episodes", collect.episodes, "episodes per task");
  col->add_option("--first-seed", collect.first_seed, "first seed");
  col->add_option("--size", collect.image_size, "view size in pixels");
  col->add_option("--after-success", collect.after_success,
                  "frames kept after the first success (-1: the whole episode)");
  col->add_option("--wander", collect.wander,
                  "frames after those in which the hand visits random waypoints (successful "
                  "episodes; docs/dataset.md)")
      ->check(CLI::NonNegativeNumber);
  col->add_option("--undone", collect.undone,
                  "frames after those from the episode's reset again, the hand around the "
                  "expert's at the success, the object not done (successful episodes; "
                  "docs/dataset.md)")
      ->check(CLI::NonNegativeNumber);
  col->add_option("--undone-spread", collect.undone_spread,
                  "half the side of the undone frames' box around the success pose, metres")
      ->check(CLI::PositiveNumber);
  col->add_option("--max-steps", collect.sim.max_steps, "steps per episode");

  std::string eval_task;
  std::string eval_policy = "expert";
  int eval_episodes = 50;
  uint64_t eval_seed = 0;
  bool eval_json = false;
  int eval_max_steps = 150;
  CLI::App* ev = app.add_subcommand("eval", "success rate of a policy (no rendering)");
  ev->add_option("--task", eval_task, "task name, or all")->required();
  ev->add_option("--policy", eval_policy, "expert, random or noisy");
  ev->add_option("--episodes", eval_episodes, "episodes");
  ev->add_option("--first-seed", eval_seed, "first seed");
  ev->add_option("--max-steps", eval_max_steps, "steps per episode");
  ev->add_flag("--json", eval_json, "print JSON");

  std::string bench_task = "drawer-open";
  int bench_size = 64;
  double bench_seconds = 5.0;
  uint32_t bench_domain = 77;
  bool bench_json = false;
  CLI::App* be = app.add_subcommand("bench", "observations per second, without and with DDS");
  be->add_option("--task", bench_task, "task");
  be->add_option("--size", bench_size, "view size");
  be->add_option("--seconds", bench_seconds, "seconds per measurement");
  be->add_option("--domain", bench_domain, "DDS domain for the DDS run (loopback)");
  be->add_flag("--json", bench_json, "print JSON");

  std::string sheet_path;
  uint64_t sheet_seed = 0;
  int sheet_scale = 2;
  CLI::App* sh = app.add_subcommand("contact-sheet", "PNG of every task at reset and at success");
  sh->add_option("--out", sheet_path, "PNG file")->required();
  sh->add_option("--seed", sheet_seed, "seed");
  sh->add_option("--scale", sheet_scale, "pixel scale");

  std::string log_level = "info";
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error");
  CLI11_PARSE(app, argc, argv);
  spdlog::set_level(spdlog::level::from_str(log_level));

  try {
    if (*serve) return Serve(bridge);
    if (*col) {
      collect.tasks = ParseTasks(collect_tasks);
      const auto summaries =
          CollectDataset(collect, [](const std::string& task, int done, int total) {
            std::fprintf(stderr, "\r%-22s %3d/%d episodes", task.c_str(), done, total);
            if (done == total) std::fprintf(stderr, "\n");
          });
      std::printf("%-22s %8s %9s %12s %8s\n", "task", "episodes", "successes", "success step",
                  "frames");
      for (const auto& s : summaries) {
        std::printf("%-22s %8d %9d %12.1f %8zu\n", s.task.c_str(), s.episodes, s.successes,
                    s.mean_success_step, s.frames);
      }
      std::printf("dataset written to %s\n", collect.out_dir.c_str());
      return 0;
    }
    if (*ev) {
      SimOptions options;
      options.max_steps = eval_max_steps;
      nlohmann::json all = nlohmann::json::array();
      for (const std::string& task : ParseTasks(eval_task)) {
        const EvalResult r = EvaluatePolicy(task, eval_policy, eval_episodes, eval_seed, options);
        const nlohmann::json j = {{"task", r.task},
                                  {"policy", r.policy},
                                  {"episodes", r.episodes},
                                  {"success_rate", r.success_rate},
                                  {"mean_success_step", r.mean_success_step}};
        if (eval_json) {
          all.push_back(j);
        } else {
          std::printf("%-22s %-7s %3d episodes  success %5.1f%%  mean success step %.1f\n",
                      r.task.c_str(), r.policy.c_str(), r.episodes, 100.0 * r.success_rate,
                      r.mean_success_step);
        }
      }
      if (eval_json) std::cout << (all.size() == 1 ? all[0] : all).dump(2) << "\n";
      return 0;
    }
    if (*be) {
      const BenchResult r = RunBench(bench_task, bench_size, bench_seconds, bench_domain);
      if (bench_json) {
        std::cout << nlohmann::json{{"task", r.task},
                                    {"image_size", r.image_size},
                                    {"seconds", r.seconds},
                                    {"obs_per_s", r.obs_per_s},
                                    {"obs_per_s_dds", r.obs_per_s_dds},
                                    {"dds_received", r.dds_received},
                                    {"gl_renderer", r.gl_renderer}}
                         .dump(2)
                  << "\n";
      } else {
        std::printf("task %s, three %dx%d views, renderer %s\n", r.task.c_str(), r.image_size,
                    r.image_size, r.gl_renderer.c_str());
        std::printf("physics + render:          %8.1f observations/s\n", r.obs_per_s);
        std::printf("physics + render + DDS:    %8.1f observations/s (%lld received)\n",
                    r.obs_per_s_dds, static_cast<long long>(r.dds_received));
      }
      return 0;
    }
    if (*sh) {
      const tevir::RgbImage im =
          MakeContactSheet(TaskNames(), sheet_seed, 64, sheet_scale, sheet_path);
      std::printf("wrote %s (%dx%d)\n", sheet_path.c_str(), im.width, im.height);
      return 0;
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tevir-sim: %s\n", e.what());
    return 1;
  }
  return 0;
}
