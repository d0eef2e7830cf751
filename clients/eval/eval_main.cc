// tevir-eval: the reward-quality benchmark (docs/reward-quality.md).
//
//   tevir-eval --tasks all|NAME[,NAME] --episodes N --first-seed S --out DIR [--text "..."]
//              [--behaviours expert,noisy,random,mismatched] [--noise 1.0] [--max-steps 150]
//              [--robustness] [--live] [--config FILE] [--bundle DIR]
//              [--connect --domain D --tag T --sim-source sim/0]
//
// Runs episodes of each task in the sim bridge with four behaviours, gets their TeViR rewards
// from tevir-server, and writes DIR/metrics.json, DIR/report.md, DIR/report.html and PNG plots.
// By default it starts its own server (the config's bundle) and sim bridge on a private
// loopback domain and stops them at the end; --connect joins running ones.

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <thread>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "base/check.h"
#include "clients/child_peer.h"
#include "clients/eval/episode.h"
#include "clients/eval/inside_episode.h"
#include "clients/eval/metrics.h"
#include "clients/eval/report.h"
#include "clients/eval/robustness.h"
#include "idl/stop_signals.h"
#include "reward_server/core/string_list.h"
#include "reward_server/service/server_config.h"
#include "reward_server/service/server_models.h"
#include "sim_bridge/tasks/task.h"

namespace {

using namespace tevir;
using namespace tevir::eval;
using std::chrono::milliseconds;
using tevir::clients::ChildPeer;
using tevir::clients::ExecutableDir;

struct Options {
  std::string tasks = "all";
  int episodes = 10;
  uint64_t first_seed = 1000;
  std::string out;
  std::string text;
  std::string behaviours = "expert,noisy,random,mismatched";
  double noise = 1.0;
  uint32_t max_steps = 150;
  bool robustness = false;
  bool live = false;
  std::string config = TEVIR_DEFAULT_CONFIG;
  std::string bundle;
  bool connect = false;
  int domain = -1;
  std::string tag;
  std::string keystore;  // DDS Security: eval's own enclave; its own peers get "server", "sim"
  std::string enclave = "eval";
  std::string sim_source = "sim/0";
  double timeout_s = 60.0;
};

std::string TaskText(const std::string& task) { return sim::MakeTask(task)->text(); }

// The tasks whose instructions the mismatched behaviour gives the server for `task`: in a shared
// scene every other task of the scene (the same first frame, another instruction), elsewhere
// the one partner of MismatchedTask.
std::vector<std::string> MismatchedTasks(const std::string& task) {
  const std::string scene = sim::SharedSceneOf(task);
  if (scene.empty()) return {MismatchedTask(task)};
  std::vector<std::string> others;
  for (const std::string& t : sim::SceneTasks(scene)) {
    if (t != task) others.push_back(t);
  }
  return others;
}

std::string Duration(double s) {
  char buf[32];
  if (s < 90) {
    std::snprintf(buf, sizeof(buf), "%.0f s", s);
  } else {
    std::snprintf(buf, sizeof(buf), "%.1f min", s / 60.0);
  }
  return buf;
}

int Run(const Options& o, const std::string& command_line) {
  const auto started = std::chrono::steady_clock::now();
  // What to run.
  const std::vector<std::string> tasks = sim::ParseTaskList(o.tasks);
  std::vector<Behaviour> behaviours;
  for (const std::string& b : SplitList(o.behaviours)) behaviours.push_back(ParseBehaviour(b));
  TEVIR_THROW_UNLESS(!behaviours.empty(), "no behaviours to run");
  TEVIR_THROW_UNLESS(o.episodes >= 1, "--episodes must be at least 1");

  ServerConfig config = LoadServerConfig(o.config);
  if (!o.bundle.empty()) config.bundle = o.bundle;
  std::filesystem::create_directories(o.out);

  // The peers: our own on a private domain, or the running ones.
  dds::DdsConfig dds = config.dds;
  dds.domain_id = o.domain >= 0 ? static_cast<uint32_t>(o.domain)
                                : (o.connect ? config.dds.domain_id : 150 + getpid() % 80);
  dds.tag = !o.tag.empty()
                ? o.tag
                : (o.connect ? config.dds.tag : "tevir-eval-" + std::to_string(getpid()));
  dds.keystore = o.keystore;
  dds.enclave = o.keystore.empty() ? "" : o.enclave;
  std::vector<std::string> security_args;  // for the peers it starts: their own enclaves
  if (!o.keystore.empty()) security_args = {"--keystore", o.keystore, "--enclave"};
  std::unique_ptr<ChildPeer> server, bridge;
  std::string sim_source = o.sim_source;
  if (!o.connect) {
    const std::string bin = ExecutableDir();
    std::filesystem::create_directories(o.out + "/logs");
    std::vector<std::string> server_args = {
        bin + "/tevir-server",         "serve", "--config", o.config,      "--domain",
        std::to_string(dds.domain_id), "--tag", dds.tag,    "--log-level", "warn"};
    if (!o.bundle.empty()) {
      server_args.push_back("--bundle");
      server_args.push_back(o.bundle);
    }
    std::vector<std::string> sim_args = {
        bin + "/tevir-sim", "serve", "--domain",    std::to_string(dds.domain_id), "--tag", dds.tag,
        "--prefix",         "eval",  "--max-steps", std::to_string(o.max_steps)};
    if (!security_args.empty()) {
      server_args.insert(server_args.end(), security_args.begin(), security_args.end());
      server_args.push_back("server");
      sim_args.insert(sim_args.end(), security_args.begin(), security_args.end());
      sim_args.push_back("sim");
    }
    server = std::make_unique<ChildPeer>(server_args, o.out + "/logs/tevir-server.log");
    bridge = std::make_unique<ChildPeer>(sim_args, o.out + "/logs/tevir-sim.log");
    sim_source = "eval/0";
    std::printf(
        "tevir-eval: started tevir-server (%s) and tevir-sim on private domain %u; logs in "
        "%s/logs\n",
        config.bundle.empty() ? config.plan_source.c_str() : config.bundle.c_str(), dds.domain_id,
        o.out.c_str());
  }

  std::atomic<bool> stop{false};
  const StopSignals signals([&] { stop = true; });
  const dds::Participant participant(dds);
  clients::SimClient sim(participant, sim_source);
  clients::RewardClient rewards(participant, "tevir-eval", 0, {sim_source},
                                clients::RewardClient::Plans::kRead);
  const milliseconds timeout(static_cast<int64_t>(o.timeout_s * 1000));
  std::optional<msg::ServerStatus> status;
  {
    // The server loads its bundle first; say why if it exits instead.
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (!status) {
      if (server && !server->Running()) {
        TEVIR_THROW_UNLESS(false, "tevir-server exited at start:\n", server->LogTail());
      }
      if (bridge && !bridge->Running())
        TEVIR_THROW_UNLESS(false, "tevir-sim exited at start:\n", bridge->LogTail());
      try {
        status = rewards.WaitForServer(milliseconds(500));
      } catch (const clients::TimeoutError&) {
        if (std::chrono::steady_clock::now() > deadline || stop) throw;
      }
    }
    sim.WaitForBridge(timeout);
  }
  std::printf("tevir-eval: server %s, model %s\n", status->server_id.c_str(),
              status->model_id.c_str());

  // The server's own encoder, in process: for the latents of the metrics inside an episode,
  // and for robustness mode, which rescores offline with it and the per-task parameters.
  std::unique_ptr<ImageEncoder> encoder = MakeServerModels(config).encoder;
  std::vector<Perturbation> settings;
  if (o.robustness) settings = PaperPerturbations();
  HandProbeSet probe;
  uint64_t fit_episodes = 0;

  ReportInput report;
  report.settings = settings;
  report.view_names = config.views;
  report.run = {{"command", command_line},
                {"model", status->model_id},
                {"server", status->server_id},
                {"tasks", tasks},
                {"episodes", o.episodes},
                {"first_seed", o.first_seed},
                {"noise_sigma", o.noise},
                {"max_steps", o.max_steps},
                {"text", o.text},
                {"robustness", o.robustness}};
  const ObservationLimits limits{config.image_width, config.image_height, config.max_image_bytes};
  size_t runs_per_seed = 0;
  for (const std::string& task : tasks) {
    for (Behaviour b : behaviours) {
      runs_per_seed += b == Behaviour::kMismatched ? MismatchedTasks(task).size() : 1;
    }
    if (!sim::SharedSceneOf(task).empty()) report.scene_tasks.push_back(task);
  }
  const size_t total = runs_per_seed * static_cast<size_t>(o.episodes);
  size_t done = 0;
  double clean_gap = 0.0;  // |server return − rescored clean return|, summed
  size_t rescored = 0;
  for (const std::string& task : tasks) {
    std::vector<RgbImage> irrelevant;
    if (o.robustness) {
      // Task-irrelevant frames: the first views of the mismatched task's scene.
      // (A shared scene's siblings share its first frame: take the skill's partner instead.)
      clients::SimResetSpec spec{MismatchedTask(sim::TaskSkill(task)), o.first_seed, o.max_steps,
                                 "", {}};
      irrelevant = DecodeObservation(sim.Reset(spec, timeout), config.views, limits);
    }
    const ViewSet views{config.views, config.WeightsFor(task)};
    const RewardParams params = config.ParamsFor(task);
    bool have_figure = false;
    for (int k = 0; k < o.episodes; ++k) {
      const uint64_t seed = o.first_seed + static_cast<uint64_t>(k);
      std::vector<std::pair<Behaviour, std::string>> runs;  // behaviour, instruction
      for (Behaviour b : behaviours) {
        if (b != Behaviour::kMismatched) {
          runs.emplace_back(b, o.text.empty() ? TaskText(task) : o.text);
          continue;
        }
        for (const std::string& other : MismatchedTasks(task)) runs.emplace_back(b, TaskText(other));
      }
      for (const auto& [b, text] : runs) {
        if (stop) {
          std::printf("tevir-eval: stopped; no report written\n");
          return 130;
        }
        EpisodeRequest req;
        req.task = task;
        req.views = config.views;
        req.limits = limits;
        req.seed = seed;
        req.behaviour = b;
        req.text = text;
        req.noise_sigma = o.noise;
        req.max_steps = o.max_steps;
        req.timeout = timeout;
        const bool figure = b == Behaviour::kExpert && !have_figure;
        req.keep_frames = o.robustness || b == Behaviour::kExpert;
        StepCallback live;
        if (o.live) {
          live = [](const EpisodeRecord& r, const StepRecord& s) {
            std::printf(
                "  %s seed %lu %-10s step %3u  r %.4f (dist %.4f, prog %.4f)  M %u  success %d\n",
                r.task.c_str(), static_cast<unsigned long>(r.seed), BehaviourName(r.behaviour),
                s.step, s.total, s.dist, s.prog, s.m, s.success ? 1 : 0);
            std::fflush(stdout);
          };
        }
        EpisodeRecord record;
        try {
          record = RunEpisode(sim, rewards, req, live);
        } catch (const std::exception& e) {
          // A sim that refused or did not answer: this episode is left out, the run goes on.
          record.task = task;
          record.seed = seed;
          record.behaviour = b;
          record.text = req.text;
          record.error = e.what();
        }
        EpisodeSummary summary = Summarise(record);
        if (b == Behaviour::kExpert) {
          // Odd episodes are held out from the hand probe's fit.
          const bool held_out = k % 2 == 1;
          MeasureLatents(*encoder, record, held_out, held_out ? 0 : fit_episodes++, &summary,
                         &probe);
        }
        if (o.robustness && record.error.empty()) {
          const PlanImages plan = eval::PlanFrames(record.plan);
          if (plan.empty()) {
            summary.error = "no plan frames arrived for rescoring";
          } else {
            const std::vector<MultiViewLatent> latents = EncodeFrames(*encoder, record.frames);
            for (size_t i = 0; i < settings.size(); ++i) {
              const PlanImages perturbed = Perturb(plan, settings[i], irrelevant, seed * 31 + i);
              const std::vector<double> r =
                  Rescore(*encoder, views, params, perturbed, latents, record.sparse);
              double sum = 0.0;
              for (double x : r) sum += x;
              summary.setting_returns.push_back(sum);
              summary.setting_voc.push_back(ValueOrderCorrelation(r));
            }
            clean_gap += std::abs(summary.setting_returns[0] - summary.ret);
            ++rescored;
          }
        }
        if (figure && record.error.empty() && !record.plan.frames.empty()) {
          report.figures.push_back(MakeFigure(record));
          have_figure = true;
        }
        report.episodes.push_back(std::move(summary));
        ++done;
        const double elapsed =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
        const double eta = elapsed / static_cast<double>(done) * static_cast<double>(total - done);
        std::printf(
            "[%zu/%zu] %s seed %lu %-10s return %8.3f  success %d%s  (%s elapsed, ETA %s)\n", done,
            total, task.c_str(), static_cast<unsigned long>(seed), BehaviourName(b), record.ret,
            record.success ? 1 : 0, record.error.empty() ? "" : ("  ERROR " + record.error).c_str(),
            Duration(elapsed).c_str(), Duration(eta).c_str());
        std::fflush(stdout);
      }
    }
  }
  try {
    const HandProbeSet::Result r = probe.Evaluate();
    const auto number = [](double v) {
      return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json();
    };
    report.hand_probe = {{"r2_real", number(r.r2_real)},
                         {"r2_plan", number(r.r2_plan)},
                         {"ridge", r.ridge},
                         {"fit_rows", r.fit_rows},
                         {"heldout_rows", r.heldout_rows},
                         {"plan_rows", r.plan_rows}};
  } catch (const InvalidArgument& e) {
    // Too few successful expert episodes (fewer than two to fit): say so in the run.
    report.run["hand_probe_skipped"] = e.what();
  }
  if (o.robustness && rescored > 0) {
    report.run["clean_rescore_mean_abs_gap"] = clean_gap / static_cast<double>(rescored);
  }
  const nlohmann::json metrics = WriteReport(o.out, report);
  const nlohmann::json& ov = metrics["overall"];
  auto fmt = [](const nlohmann::json& v) {
    char buf[32];
    if (!v.is_number()) return std::string("n/a");
    std::snprintf(buf, sizeof(buf), "%.3f", v.get<double>());
    return std::string(buf);
  };
  std::printf(
      "tevir-eval: overall AUROC %s, VOC %s, returns expert %s noisy %s random %s mismatched %s; "
      "expert above random on %d of %zu tasks\n",
      fmt(ov["auroc"]).c_str(), fmt(ov["voc"]).c_str(), fmt(ov["returns"]["expert"]).c_str(),
      fmt(ov["returns"]["noisy"]).c_str(), fmt(ov["returns"]["random"]).c_str(),
      fmt(ov["returns"]["mismatched"]).c_str(), ov["tasks_expert_above_random"].get<int>(),
      tasks.size());
  std::printf(
      "tevir-eval: inside an episode: unlock time error %s, median u/e %s, final M random %s "
      "noisy %s, hand probe R² real %s plan %s\n",
      fmt(ov["unlock_time_error"]).c_str(), fmt(ov["unlock_ratio_median"]).c_str(),
      fmt(ov["random_final_m"]).c_str(), fmt(ov["noisy_final_m"]).c_str(),
      fmt(ov.value("hand_probe_r2_real", nlohmann::json())).c_str(),
      fmt(ov.value("hand_probe_r2_plan", nlohmann::json())).c_str());
  if (!report.scene_tasks.empty()) {
    std::printf(
        "tevir-eval: shared scenes: largest mismatched/matched return ratio %s, instruction "
        "accuracy %s\n",
        fmt(ov["instruction_return_ratio"]).c_str(), fmt(ov["instruction_accuracy"]).c_str());
  }
  std::printf(
      "tevir-eval: wrote %s/metrics.json, report.md, report.html and plots (%s)\n", o.out.c_str(),
      Duration(std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count())
          .c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  // As tevir-server does: the robustness mode's encoder shares the cores with the server it
  // started, and OpenMP's spinning pools made it several times slower (docs/BENCHMARKS.md).
  UseOneOpenMpThread(argv);
  CLI::App app{"tevir-eval: how good is the TeViR reward on a task (docs/reward-quality.md)"};
  Options o;
  app.add_option("--tasks", o.tasks, "all, or a comma-separated list of task names");
  app.add_option("--episodes", o.episodes, "seeds per task and behaviour");
  app.add_option("--first-seed", o.first_seed,
                 "first sim seed (default 1000: not a training seed)");
  app.add_option("--out", o.out, "report folder")->required();
  app.add_option("--text", o.text, "instruction given to the server instead of the task's own");
  app.add_option("--behaviours", o.behaviours,
                 "comma-separated: expert, noisy, random, mismatched");
  app.add_option("--noise", o.noise, "σ of the noisy expert's Gaussian action noise");
  app.add_option("--max-steps", o.max_steps, "steps per episode");
  app.add_flag("--robustness", o.robustness,
               "also rescore every episode against perturbed plans (the paper's study)");
  app.add_flag("--live", o.live, "print every step's reward as it arrives");
  app.add_option("--config", o.config, "server config (its bundle, views and per-task θ)")
      ->check(CLI::ExistingFile);
  app.add_option("--bundle", o.bundle, "model bundle instead of the config's")
      ->check(CLI::ExistingDirectory);
  app.add_flag("--connect", o.connect, "join a running tevir-server and tevir-sim");
  app.add_option("--domain", o.domain, "DDS domain (with --connect: the config's by default)");
  app.add_option("--tag", o.tag, "DDS discovery tag");
  app.add_option("--keystore", o.keystore,
                 "DDS Security keystore (docs/security.md); the peers it starts use its server "
                 "and sim enclaves");
  app.add_option("--enclave", o.enclave, "tevir-eval's own enclave in the keystore");
  app.add_option("--sim-source", o.sim_source, "with --connect: the sim environment to drive");
  app.add_option("--timeout", o.timeout_s, "seconds to wait for a peer's answer");
  CLI11_PARSE(app, argc, argv);
  spdlog::set_level(spdlog::level::warn);
  std::string command_line = "tevir-eval";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    command_line += a.find(' ') == std::string::npos ? " " + a : " \"" + a + "\"";
  }
  try {
    return Run(o, command_line);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tevir-eval: %s\n", e.what());
    return 1;
  }
}
