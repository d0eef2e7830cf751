// tevir-rl: the RL worker (docs/rl.md). SAC on the sim's low-dimensional state, rewarded by
// tevir-server from the camera images alone (or by the sim's sparse/shaped reward, for
// reference).
//
//   tevir-rl train --task T --mode M --seed S --out DIR [--resume] [--steps N] [--envs N] ...
//   tevir-rl study --plan FILE --out DIR [--parallel P] [--report-only]
//   tevir-rl bench --envs 1,4,8 --steps N
//   tevir-rl trace --task T --policy POLICY --episodes N --out FILE.jsonl
//       (POLICY: expert, random, hold:X,Y,Z[/X,Y,Z...], replay:FILE or RUN_DIR)
//
// train and bench start their own tevir-server (the --server-config) and tevir-sim on a
// private loopback domain, or --connect to running ones.

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "base/check.h"
#include "clients/child_peer.h"
#include "clients/rl/dds_environment.h"
#include "clients/rl/replay_buffer.h"
#include "clients/rl/rl_config.h"
#include "clients/rl/sac_agent.h"
#include "clients/rl/state_oracle.h"
#include "clients/rl/study.h"
#include "clients/rl/trace.h"
#include "clients/rl/trainer.h"
#include "idl/dds.h"
#include "idl/stop_signals.h"
#include "reward_server/core/string_list.h"
#include "sim_bridge/tasks/task.h"

namespace {

using namespace tevir;
using std::chrono::milliseconds;

// Where the peers are: our own (started here) or running ones.
struct PeerOptions {
  std::string server_config = TEVIR_DEFAULT_SERVER_CONFIG;
  std::string bundle;
  bool connect = false;
  int domain = -1;
  std::string tag;
  std::string prefix = "rl";
  double start_timeout_s = 60.0;
  std::string keystore;  // DDS Security: the worker's enclave; its own peers get "server", "sim"
  std::string enclave = "worker";
};

struct Peers {
  std::unique_ptr<clients::ChildPeer> server, bridge;
  dds::DdsConfig dds;
  std::string prefix;
};

Peers StartPeers(const PeerOptions& o, int envs, int max_steps, const std::string& log_dir) {
  Peers p;
  p.dds.interface = "lo";
  p.dds.domain_id = o.domain >= 0 ? static_cast<uint32_t>(o.domain)
                                  : (o.connect ? 0u : 150 + static_cast<uint32_t>(getpid() % 80));
  p.dds.tag = !o.tag.empty() ? o.tag : (o.connect ? "" : "tevir-rl-" + std::to_string(getpid()));
  p.prefix = o.prefix;
  p.dds.keystore = o.keystore;
  p.dds.enclave = o.keystore.empty() ? "" : o.enclave;
  if (o.connect) return p;
  const std::string bin = clients::ExecutableDir();
  std::filesystem::create_directories(log_dir);
  std::vector<std::string> server_args = {
      bin + "/tevir-server",           "serve", "--config", o.server_config, "--domain",
      std::to_string(p.dds.domain_id), "--tag", p.dds.tag,  "--log-level",   "warn"};
  if (!o.bundle.empty()) {
    server_args.push_back("--bundle");
    server_args.push_back(o.bundle);
  }
  std::vector<std::string> sim_args = {bin + "/tevir-sim",
                                       "serve",
                                       "--domain",
                                       std::to_string(p.dds.domain_id),
                                       "--tag",
                                       p.dds.tag,
                                       "--prefix",
                                       p.prefix,
                                       "--envs",
                                       std::to_string(envs),
                                       "--max-steps",
                                       std::to_string(max_steps)};
  if (!o.keystore.empty()) {
    for (auto* args : {&server_args, &sim_args}) {
      args->insert(args->end(), {"--keystore", o.keystore, "--enclave"});
    }
    server_args.push_back("server");
    sim_args.push_back("sim");
  }
  p.server = std::make_unique<clients::ChildPeer>(server_args, log_dir + "/tevir-server.log");
  p.bridge = std::make_unique<clients::ChildPeer>(sim_args, log_dir + "/tevir-sim.log");
  return p;
}

// Waits for the server's heartbeat and for every environment's bridge; says why if a peer
// exits instead.
void WaitForPeers(Peers& p, rl::DdsPeers& dds_peers, std::vector<rl::DdsEnvironment*> envs,
                  double timeout_s) {
  const auto deadline =
      std::chrono::steady_clock::now() + milliseconds(static_cast<int64_t>(timeout_s * 1000));
  for (;;) {
    if (p.server && !p.server->Running())
      TEVIR_THROW_UNLESS(false, "tevir-server exited at start:\n", p.server->LogTail());
    if (p.bridge && !p.bridge->Running())
      TEVIR_THROW_UNLESS(false, "tevir-sim exited at start:\n", p.bridge->LogTail());
    try {
      dds_peers.rewards.WaitForServer(milliseconds(500));
      break;
    } catch (const clients::TimeoutError&) {
      if (std::chrono::steady_clock::now() > deadline) {
        throw clients::TimeoutError("no tevir-server heartbeat within " +
                                    std::to_string(static_cast<int>(timeout_s)) + " s");
      }
    }
  }
  for (rl::DdsEnvironment* e : envs)
    e->WaitForBridge(milliseconds(static_cast<int64_t>(timeout_s * 1000)));
}

rl::DdsEnvironmentOptions EnvOptions(const rl::RlConfig& c) {
  rl::DdsEnvironmentOptions o;
  o.task_name = c.task;
  o.text = c.text;
  o.overrides = rl::OverridesFor(c.mode, c.beta);
  o.max_steps = static_cast<uint32_t>(c.max_episode_steps);
  o.sim_timeout = milliseconds(static_cast<int64_t>(c.sim_timeout_s * 1000));
  o.reward_timeout = milliseconds(static_cast<int64_t>(c.reward_timeout_s * 1000));
  o.busy_retries = c.busy_retries;
  return o;
}

void Log(const std::string& line) {
  std::printf("tevir-rl: %s\n", line.c_str());
  std::fflush(stdout);
}

rl::StateOracleOptions OracleOptions(const rl::RlConfig& c) {
  rl::StateOracleOptions o;
  o.horizon = c.horizon;
  o.alpha = c.oracle_alpha;
  o.length_m = c.oracle_length_m;
  o.reach_m = c.oracle_reach_m;
  o.object = c.oracle_object;
  o.dist_to_farthest = c.oracle_dist_to == "farthest";
  o.dist = c.oracle_dist;
  o.final_object = c.oracle_final == "object";
  o.final_weight = c.oracle_final_weight;
  o.final_fraction = c.oracle_final_fraction;
  o.skip = c.oracle_skip;
  o.progress_from_pointer = c.oracle_progress_from == "pointer";
  return o;
}

// One training run against DDS peers; writes OUT/summary.json when it finishes.
int Train(const rl::RlConfig& config, const PeerOptions& po, const std::string& out, bool resume,
          std::atomic<bool>* stop) {
  sim::ParseTaskList(config.task);  // an unknown task is refused before anything starts
  std::filesystem::create_directories(out);
  Peers peers = StartPeers(po, config.envs, config.max_episode_steps, out + "/logs");
  if (peers.server) {
    Log("started tevir-server (" + po.server_config + ") and tevir-sim (" +
        std::to_string(config.envs) + " envs) on private domain " +
        std::to_string(peers.dds.domain_id) + "; logs in " + out + "/logs");
  }
  const dds::Participant participant(peers.dds);
  rl::DdsPeers dds_peers(participant, peers.prefix);
  std::vector<std::unique_ptr<rl::DdsEnvironment>> made;
  const rl::DdsEnvironmentOptions env_options = EnvOptions(config);
  for (int i = 0; i < config.envs; ++i) {
    made.push_back(std::make_unique<rl::DdsEnvironment>(
        dds_peers, peers.prefix + "/" + std::to_string(i), env_options));
    made.back()->set_server_wait(milliseconds(static_cast<int64_t>(config.server_wait_s * 1000)));
  }
  std::vector<rl::DdsEnvironment*> raw;
  for (auto& e : made) raw.push_back(e.get());
  WaitForPeers(peers, dds_peers, raw, po.start_timeout_s);
  const std::optional<msg::ServerStatus> status = dds_peers.rewards.LatestServerStatus();
  if (status) Log("server " + status->server_id + ", model " + status->model_id);
  rl::RlConfig run = config;
  if (status) run.reward_source = status->server_id + " (model " + status->model_id + ")";
  run.reward_source += peers.server ? ", started with --config " + po.server_config
                                    : ", a running server (--connect)";

  rl::Trainer trainer(run, out, Log);
  const rl::RunSummary s = trainer.Run(
      // The trainer asks once per environment: hand over the ones the peers were awaited with.
      [&](int i) -> std::unique_ptr<rl::Environment> {
        std::unique_ptr<rl::Environment> env = std::move(made.at(static_cast<size_t>(i)));
        if (config.mode != rl::RewardMode::kStateOracle) return env;
        return std::make_unique<rl::StateOracleEnvironment>(
            std::move(env), config.task, config.max_episode_steps, OracleOptions(config));
      },
      resume, stop);
  nlohmann::json summary = {{"task", config.task},
                            {"mode", rl::RewardModeName(config.mode)},
                            {"progress_feature", config.progress_feature},
                            {"normalize_reward", config.normalize_reward},
                            {"seed", config.seed},
                            {"finished", s.finished},
                            {"env_steps", s.env_steps},
                            {"updates", s.updates},
                            {"wall_s", s.wall_s},
                            {"dropped_by_status", s.dropped_by_status},
                            {"lost_episodes", s.lost_episodes},
                            {"busy_retries", s.busy_retries},
                            {"final_success", s.evals.empty() ? 0.0 : s.evals.back().success_rate},
                            {"server_model", status ? status->model_id : ""}};
  std::ofstream(out + "/summary.json") << summary.dump(1) << "\n";
  if (!s.finished) {
    Log("stopped at " + std::to_string(s.env_steps) +
        " env steps; --resume goes on from the "
        "checkpoint");
    return 3;
  }
  Log("finished: " + std::to_string(s.env_steps) + " env steps, final success " +
      std::to_string(summary["final_success"].get<double>()) + ", " +
      std::to_string(static_cast<int>(s.wall_s)) + " s; report in " + out + "/report.md");
  return 0;
}

// Episodes of one policy (the scripted expert, a random one, or a run's trained actor),
// every step with the Reward's components, to OUT (JSONL, one line per episode: docs/rl.md,
// "Traces"). One environment; episodes run one after another from first_seed.
int Trace(const rl::RlConfig& config, const PeerOptions& po, const std::string& policy_arg,
          int episodes, uint64_t first_seed, const std::string& out, std::atomic<bool>* stop) {
  sim::ParseTaskList(config.task);
  TEVIR_THROW_UNLESS(episodes >= 1, "--episodes must be at least 1, not ", episodes);
  rl::TracePolicy policy;
  if (policy_arg == "expert" || policy_arg == "random") {
    policy.kind = policy_arg == "expert" ? rl::TracePolicy::kExpert : rl::TracePolicy::kRandom;
    policy.name = policy_arg;
  } else if (policy_arg.rfind("hold:", 0) == 0) {
    policy = rl::ParseHoldPolicy(policy_arg);
  } else if (policy_arg.rfind("replay:", 0) == 0) {
    policy = rl::ParseReplayPolicy(policy_arg);
  } else {
    policy = rl::LoadActorPolicy(policy_arg, config.sac);
  }
  policy.horizon = config.horizon;
  const std::filesystem::path out_path(out);
  const std::string dir =
      out_path.has_parent_path() ? out_path.parent_path().string() : std::string(".");
  std::filesystem::create_directories(dir);
  Peers peers = StartPeers(po, 1, config.max_episode_steps, dir + "/logs");
  const dds::Participant participant(peers.dds);
  rl::DdsPeers dds_peers(participant, peers.prefix);
  auto dds_env =
      std::make_unique<rl::DdsEnvironment>(dds_peers, peers.prefix + "/0", EnvOptions(config));
  dds_env->set_server_wait(milliseconds(static_cast<int64_t>(config.server_wait_s * 1000)));
  WaitForPeers(peers, dds_peers, {dds_env.get()}, po.start_timeout_s);
  // With --mode state-oracle every step also carries the oracle's reward and pointer.
  std::unique_ptr<rl::Environment> env = std::move(dds_env);
  if (config.mode == rl::RewardMode::kStateOracle) {
    env = std::make_unique<rl::StateOracleEnvironment>(
        std::move(env), config.task, config.max_episode_steps, OracleOptions(config));
  }
  std::ofstream file(out + ".tmp");
  int successes = 0, written = 0;
  for (int i = 0; i < episodes && !*stop; ++i) {
    const uint64_t seed = first_seed + static_cast<uint64_t>(i);
    const nlohmann::json e = rl::TraceEpisode(env.get(), policy, seed);
    file << e.dump() << "\n";
    ++written;
    successes += e["success"].get<bool>() ? 1 : 0;
    const nlohmann::json& last = e["steps"].back();
    Log("seed " + std::to_string(seed) + ": success " + (e["success"].get<bool>() ? "yes" : "no") +
        ", final M " + (last.contains("m") ? std::to_string(last["m"].get<int>()) : "?") +
        (e["lost"].get<bool>() ? " (lost: the server went away)" : ""));
  }
  file.close();
  std::filesystem::rename(out + ".tmp", out);
  Log(std::to_string(written) + " episodes of " + policy.name + " on " + config.task + ", " +
      std::to_string(successes) + " successful; trace in " + out);
  return written == episodes ? 0 : 3;
}

// Env steps/s of the whole loop at each environment count, and where the time went.
int Bench(rl::RlConfig config, const PeerOptions& po, const std::string& envs_list,
          const std::string& out, std::atomic<bool>* stop) {
  std::vector<int> counts;
  for (const std::string& s : SplitList(envs_list)) counts.push_back(std::stoi(s));
  TEVIR_THROW_UNLESS(!counts.empty(), "--envs needs at least one count");
  nlohmann::json results = nlohmann::json::array();
  std::printf("%5s %10s %10s %7s %7s %7s %7s %8s\n", "envs", "steps/s", "updates/s", "sim%",
              "reward%", "act%", "wait%", "learner%");
  for (int n : counts) {
    rl::RlConfig c = config;
    c.envs = n;
    c.eval_episodes = 1;
    c.eval_every = c.env_steps * 10;
    c.checkpoint_every = c.env_steps * 10;
    c.checkpoint_replay = false;
    const std::string dir = out + "/envs-" + std::to_string(n);
    std::filesystem::remove_all(dir);
    if (Train(c, po, dir, false, stop) != 0) return 1;
    const std::vector<rl::EvalRow> rows = rl::ReadMetrics(dir + "/metrics.jsonl");
    const rl::EvalRow& r = rows.back();
    const rl::TimeSplit& t = r.time_s;
    const double env_total = t.env_threads();
    const double train_s = r.env_steps / std::max(r.env_steps_per_s, 1e-9);
    auto pct = [&](double v, double of) { return of > 0 ? 100.0 * v / of : 0.0; };
    std::printf("%5d %10.1f %10.1f %7.1f %7.1f %7.1f %7.1f %8.1f\n", n, r.env_steps_per_s,
                r.updates / train_s, pct(t.sim, env_total), pct(t.reward, env_total),
                pct(t.act, env_total), pct(t.throttle, env_total), pct(t.learn, train_s));
    results.push_back(
        {{"envs", n},
         {"env_steps_per_s", r.env_steps_per_s},
         {"updates_per_s", r.updates / train_s},
         {"train_s", train_s},
         {"env_thread_s",
          {{"sim", t.sim}, {"reward", t.reward}, {"act", t.act}, {"throttle", t.throttle}}},
         {"learner_s", t.learn}});
  }
  std::ofstream(out + "/bench.json") << results.dump(1) << "\n";
  std::printf(
      "(sim%%, reward%%, act%%, wait%%: shares of the environment threads' time; "
      "learner%%: the learner thread's busy share of the training time)\n");
  return 0;
}

// Updates per second of the SAC learner alone, at each network width and batch size.
int BenchLearner(const std::string& hidden_list, const std::string& batch_list, int updates) {
  std::printf("%7s %6s %10s %12s\n", "hidden", "batch", "updates/s", "ms/update");
  nlohmann::json results = nlohmann::json::array();
  for (const std::string& h : SplitList(hidden_list)) {
    for (const std::string& b : SplitList(batch_list)) {
      rl::SacConfig c;
      c.hidden = std::stoi(h);
      rl::SacAgent agent(c, 12, 4);
      rl::ReplayBuffer replay(4096, 12, 4);
      std::mt19937_64 rng(1);
      std::normal_distribution<double> n(0.0, 1.0);
      for (int i = 0; i < 4096; ++i) {
        std::vector<double> s(12), a(4), s2(12);
        for (double& v : s) v = n(rng);
        for (double& v : a) v = std::tanh(n(rng));
        for (double& v : s2) v = n(rng);
        replay.Add(s, a, n(rng), s2, 1.0);
      }
      const int batch = std::stoi(b);
      for (int i = 0; i < 20; ++i) agent.Update(replay.Sample(batch, 1.0, rng));  // warm-up
      const auto t0 = std::chrono::steady_clock::now();
      for (int i = 0; i < updates; ++i) agent.Update(replay.Sample(batch, 1.0, rng));
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::printf("%7d %6d %10.1f %12.2f\n", c.hidden, batch, updates / s, 1000.0 * s / updates);
      results.push_back({{"hidden", c.hidden}, {"batch", batch}, {"updates_per_s", updates / s}});
    }
  }
  std::printf("%s\n", results.dump().c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"tevir-rl: SAC rewarded by tevir-server (docs/rl.md)"};
  app.require_subcommand(1);
  std::string config_path = TEVIR_DEFAULT_RL_CONFIG;
  PeerOptions po;
  rl::RlConfig cli;  // only for the flags' storage; merged over the file below
  std::string mode, out, envs_list = "1,4,8", plan;
  bool resume = false, report_only = false;
  int parallel = 1;
  std::optional<int64_t> steps, eval_every, random_steps, expert_steps, checkpoint_every;
  std::optional<int> envs, eval_episodes, hidden, batch, max_episode_steps;
  std::optional<double> utd, beta, reward_scale;
  std::optional<uint64_t> seed;
  std::optional<std::string> task;
  bool progress_feature = false, normalize_reward = false, no_replay = false, eval_trace = false;

  auto add_run_options = [&](CLI::App* sub) {
    sub->add_option("--config", config_path, "RL config (run: and sac: sections)");
    sub->add_option("--task", task, "task name");
    sub->add_option("--mode", mode,
                    "tevir, tevir+, sparse, shaped, no-dist, no-prog, no-expl, state-oracle");
    sub->add_option("--seed", seed, "run seed");
    sub->add_option("--steps", steps, "training env steps");
    sub->add_option("--envs", envs, "parallel environments");
    sub->add_option("--max-episode-steps", max_episode_steps, "steps per episode");
    sub->add_option("--eval-every", eval_every, "env steps between evaluations");
    sub->add_option("--eval-episodes", eval_episodes, "episodes per evaluation");
    sub->add_option("--random-steps", random_steps, "uniform-random steps before learning");
    sub->add_option("--expert-steps", expert_steps,
                    "episodes started before this many env steps act with the scripted expert "
                    "(a diagnostic; docs/rl.md)");
    sub->add_option("--checkpoint-every", checkpoint_every, "env steps between checkpoints");
    sub->add_option("--utd", utd, "updates per env step");
    sub->add_option("--batch", batch, "batch size");
    sub->add_option("--hidden", hidden, "hidden units per layer");
    sub->add_option("--beta", beta, "exploration weight β asked of the server");
    sub->add_option("--reward-scale", reward_scale, "reward multiplier");
    sub->add_flag("--progress-feature", progress_feature, "append M_t/H to the agent's state");
    sub->add_flag("--normalize-reward", normalize_reward, "divide rewards by their running std");
    sub->add_flag("--eval-trace", eval_trace,
                  "write every evaluation step to OUT/traces/eval-<env steps>.jsonl");
    sub->add_flag("--no-replay-checkpoint", no_replay,
                  "leave the replay buffer out of checkpoints");
    sub->add_option("--server-config", po.server_config, "tevir-server config for our own server");
    sub->add_option("--bundle", po.bundle, "model bundle for our own server");
    sub->add_flag("--connect", po.connect, "join a running tevir-server and tevir-sim");
    sub->add_option("--domain", po.domain, "DDS domain");
    sub->add_option("--tag", po.tag, "DDS discovery tag");
    sub->add_option("--prefix", po.prefix, "the bridge's source prefix (sources PREFIX/i)");
    sub->add_option("--keystore", po.keystore,
                    "DDS Security keystore (docs/security.md); the peers it starts use its "
                    "server and sim enclaves");
    sub->add_option("--enclave", po.enclave, "the worker's own enclave in the keystore");
  };
  CLI::App* train = app.add_subcommand("train", "one training run");
  add_run_options(train);
  train->add_option("--out", out, "output folder")->required();
  train->add_flag("--resume", resume, "go on from OUT/checkpoint");
  CLI::App* study = app.add_subcommand("study", "a grid of runs, one comparison table");
  study->add_option("--plan", plan, "study plan (YAML: steps, cells)")->required();
  study->add_option("--out", out, "study folder")->required();
  study->add_option("--parallel", parallel, "cells run side by side");
  study->add_option("--config", config_path, "RL config every cell starts from");
  study->add_option("--server-config", po.server_config, "tevir-server config");
  study->add_option("--bundle", po.bundle, "model bundle");
  study->add_flag("--report-only", report_only, "only redraw the table and plots");
  CLI::App* bench = app.add_subcommand("bench", "env steps/s of the loop at N environments");
  add_run_options(bench);
  bench->add_option("--envs-list", envs_list, "environment counts, e.g. 1,4,8");
  bench->add_option("--out", out, "output folder")->default_val("build/rl-bench");
  CLI::App* trace = app.add_subcommand(
      "trace", "episodes of the expert, a random policy or a run's actor, step by step");
  add_run_options(trace);
  std::string trace_policy = "expert";
  int trace_episodes = 10;
  uint64_t trace_first_seed = 5000;
  trace->add_option("--policy", trace_policy,
                    "expert, random, hold:X,Y,Z (the hand driven to a point and kept there; "
                    "hold:A/B/C through the waypoints A and B), "
                    "replay:TRACE.jsonl (a trace's actions, by seed), or a run folder (its "
                    "checkpoint's actor, deterministic)");
  trace->add_option("--episodes", trace_episodes, "episodes");
  trace->add_option("--first-seed", trace_first_seed, "the first episode's seed");
  trace->add_option("--out", out, "the trace file (JSONL)")->required();
  CLI::App* bench_learner =
      app.add_subcommand("bench-learner", "SAC updates/s alone, by network width and batch");
  std::string hidden_list = "64,128,256", batch_list = "64,128,256";
  int bench_updates = 200;
  bench_learner->add_option("--hidden", hidden_list, "widths, e.g. 64,128,256");
  bench_learner->add_option("--batch", batch_list, "batch sizes");
  bench_learner->add_option("--updates", bench_updates, "timed updates per setting");
  CLI11_PARSE(app, argc, argv);
  if (*bench_learner) return BenchLearner(hidden_list, batch_list, bench_updates);

  try {
    spdlog::set_level(spdlog::level::warn);
    rl::RlConfig config = rl::LoadRlConfig(config_path);
    if (task) config.task = *task;
    if (!mode.empty()) config.mode = rl::ParseRewardMode(mode);
    if (seed) config.seed = *seed;
    if (steps) config.env_steps = *steps;
    if (envs) config.envs = *envs;
    if (max_episode_steps) config.max_episode_steps = *max_episode_steps;
    if (eval_every) config.eval_every = *eval_every;
    if (eval_episodes) config.eval_episodes = *eval_episodes;
    if (random_steps) config.random_steps = *random_steps;
    if (expert_steps) config.expert_steps = *expert_steps;
    if (checkpoint_every) config.checkpoint_every = *checkpoint_every;
    if (utd) config.utd = *utd;
    if (batch) config.batch_size = *batch;
    if (hidden) config.sac.hidden = *hidden;
    if (beta) config.beta = *beta;
    if (reward_scale) config.reward_scale = *reward_scale;
    if (progress_feature) config.progress_feature = true;
    if (normalize_reward) config.normalize_reward = true;
    if (no_replay) config.checkpoint_replay = false;
    if (eval_trace) config.eval_trace = true;
    config.Validate();

    std::atomic<bool> stop{false};
    const StopSignals signals([&] { stop = true; });
    if (*train) return Train(config, po, out, resume, &stop);
    if (*bench) return Bench(config, po, envs_list, out, &stop);
    if (*trace) {
      return Trace(config, po, trace_policy, trace_episodes, trace_first_seed, out, &stop);
    }
    rl::StudyOptions so;
    so.plan_path = plan;
    so.out_dir = out;
    so.parallel = parallel;
    so.report_only = report_only;
    so.rl_config = config_path;
    so.server_config = po.server_config;
    so.bundle = po.bundle;
    so.executable = clients::ExecutableDir() + "/tevir-rl";
    return rl::RunStudy(so, &stop);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tevir-rl: %s\n", e.what());
    return 1;
  }
}
