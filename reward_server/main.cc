// tevir-server: the TeViR reward daemon, and its offline scoring command.
//
//   tevir-server serve --config FILE [--domain D] [--tag T] [--bundle DIR]
//                                        serve rewards over DDS until SIGINT/SIGTERM
//   tevir-server score FILE              score a trajectory of embeddings (JSON) offline
//   tevir-server status [--domain D]     print a running server's heartbeat (a health check)
//   tevir-server bench [--workers N]     a server here and tevir-load against it

#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <thread>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "base/check.h"
#include "idl/dds.h"
#include "idl/stop_signals.h"
#include "reward_server/service/score.h"
#include "reward_server/service/server_bench.h"
#include "reward_server/service/server_config.h"
#include "reward_server/service/server_models.h"
#include "reward_server/service/server_node.h"

namespace {

int Score(const std::string& path) {
  nlohmann::json input;
  try {
    std::ifstream in(path);
    TEVIR_THROW_UNLESS(in.good(), "cannot open '", path, "'");
    in >> input;
  } catch (const nlohmann::json::exception& e) {
    std::cerr << "tevir-server score: '" << path << "' is not valid JSON: " << e.what() << "\n";
    return 2;
  }
  try {
    std::cout << tevir::ScoreTrajectory(input).dump(2) << "\n";
  } catch (const tevir::InvalidArgument& e) {
    std::cerr << "tevir-server score: " << e.what() << "\n";
    return 2;
  }
  return 0;
}

// Command-line settings that replace the config file's.
struct ServeOverrides {
  int domain = -1;       // dds.domain_id
  std::string tag;       // dds.tag
  std::string bundle;    // bundle folder (relative to the working directory)
  std::string keystore;  // dds.security.keystore (relative to the working directory)
  std::string enclave;   // dds.security.enclave
};

int Serve(const std::string& config_path, const std::string& log_level,
          const ServeOverrides& overrides) {
  tevir::ServerConfig config;
  if (!config_path.empty()) config = tevir::LoadServerConfig(config_path);
  if (overrides.domain >= 0) config.dds.domain_id = overrides.domain;
  if (!overrides.tag.empty()) config.dds.tag = overrides.tag;
  if (!overrides.keystore.empty()) config.dds.keystore = overrides.keystore;
  if (!overrides.enclave.empty()) config.dds.enclave = overrides.enclave;
  if (!overrides.bundle.empty()) config.bundle = overrides.bundle;
  config.Validate();
  spdlog::set_level(spdlog::level::from_str(log_level.empty() ? config.log_level : log_level));

  tevir::ServerNode node(config, tevir::MakeServerModels(config));
  const tevir::StopSignals signals([&node] { node.Stop(); });
  node.Run();
  return 0;
}

// Waits for a ServerStatus on the domain and prints it: exit 0 when one came, 3 when none did
// within `timeout_s` (a container's health check, docs/operations.md).
int Status(const tevir::dds::DdsConfig& dds, double timeout_s, bool json) {
  using namespace tevir;
  dds::Participant participant(dds);
  dds::Reader<msg::ServerStatus> reader(participant, dds::kServerStatusTopic,
                                        dds::QosProfile::kStatus);
  std::vector<msg::ServerStatus> got;
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::milliseconds(static_cast<int64_t>(timeout_s * 1000));
  while (got.empty() && std::chrono::steady_clock::now() < deadline) {
    reader.Take(&got, 16);
    if (got.empty()) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (got.empty()) {
    std::cerr << "tevir-server status: no server heard on domain " << dds.domain_id << " within "
              << timeout_s << " s\n";
    return 3;
  }
  for (const msg::ServerStatus& s : got) {
    const nlohmann::json j = {{"server_id", s.server_id},
                              {"version", s.version},
                              {"model_id", s.model_id},
                              {"uptime_s", s.uptime_s},
                              {"episodes_active", s.episodes_active},
                              {"episodes_waiting", s.episodes_waiting},
                              {"queue_depth", s.queue_depth},
                              {"workers", s.workers},
                              {"load", s.load},
                              {"rewards_ok", s.rewards_ok},
                              {"rewards_error", s.rewards_error},
                              {"rewards_dropped", s.rewards_dropped},
                              {"cpu_s", s.cpu_s},
                              {"rss_mb", s.rss_mb}};
    if (json) {
      std::cout << j.dump() << "\n";
    } else {
      std::printf(
          "%s (%s, model %s): up %.0f s, %u episodes, queue %u, load %.2f, %llu rewards "
          "ok, %llu errors, CPU %.1f s, RSS %.0f MB\n",
          s.server_id.c_str(), s.version.c_str(), s.model_id.c_str(), s.uptime_s, s.episodes_active,
          s.queue_depth, s.load, static_cast<unsigned long long>(s.rewards_ok),
          static_cast<unsigned long long>(s.rewards_error), s.cpu_s, s.rss_mb);
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  // One OpenMP thread per worker thread; set OMP_NUM_THREADS yourself to choose another.
  tevir::UseOneOpenMpThread(argv);
  CLI::App app{"tevir-server: the TeViR reward service"};
  app.require_subcommand(1);
  std::string config_path;
  std::string log_level;
  CLI::App* serve = app.add_subcommand("serve", "serve rewards over DDS until SIGINT/SIGTERM");
  serve->add_option("-c,--config", config_path, "YAML config file (docs/operations.md)")
      ->check(CLI::ExistingFile);
  serve->add_option("--log-level", log_level, "trace, debug, info, warn, error (overrides config)");
  ServeOverrides serve_overrides;
  serve->add_option("--domain", serve_overrides.domain, "DDS domain id (overrides config)");
  serve->add_option("--tag", serve_overrides.tag, "DDS discovery tag (overrides config)");
  serve->add_option("--keystore", serve_overrides.keystore,
                    "DDS Security keystore (overrides config; docs/security.md)");
  serve->add_option("--enclave", serve_overrides.enclave,
                    "this server's enclave in the keystore (overrides config)");
  serve->add_option("--bundle", serve_overrides.bundle, "model bundle folder (overrides config)")
      ->check(CLI::ExistingDirectory);
  std::string score_file;
  CLI::App* score = app.add_subcommand("score", "score a JSON trajectory of embeddings offline");
  score->add_option("file", score_file, "input JSON (docs/reward.md)")->required();
  tevir::ServerBenchOptions bench_options;
  bool bench_json = false;
  CLI::App* bench =
      app.add_subcommand("bench", "latency and throughput with simulated RL workers on loopback");
  bench->add_option("--workers", bench_options.workers, "simulated workers in lockstep");
  bench->add_option("--seconds", bench_options.seconds, "how long they send");
  bench->add_option("--steps", bench_options.episode_steps, "steps per episode");
  bench->add_option("-c,--config", bench_options.config_path, "server config")
      ->check(CLI::ExistingFile);
  bench->add_option("--keystore", bench_options.keystore,
                    "DDS Security keystore: the server and the workers take its bench "
                    "enclave (docs/security.md)");
  bench->add_option("--encoding", bench_options.encoding, "views as raw, png or jpeg")
      ->check(CLI::IsMember({"raw", "png", "jpeg"}));
  bench->add_option("--rate", bench_options.rate_hz,
                    "open loop: steps per second per worker (0: lockstep)");
  bench->add_flag("--read-plans", bench_options.read_plans,
                  "the workers read the Plans (plan ms), as a viewer would");
  bench->add_flag("--json", bench_json, "print JSON");
  tevir::StepBenchOptions step_options;
  bool step_json = false;
  CLI::App* bench_step = app.add_subcommand(
      "bench-step", "the CPU cost of one rewarded step, split, against this thread's GEMM rate");
  bench_step->add_option("-c,--config", step_options.config_path, "server config")
      ->check(CLI::ExistingFile);
  bench_step->add_option("--encoding", step_options.encoding, "views as raw or png")
      ->check(CLI::IsMember({"raw", "png"}));
  bench_step->add_option("--batch", step_options.batch, "observations encoded together");
  bench_step->add_option("--runs", step_options.runs, "timed observations per measurement");
  bench_step->add_flag("--json", step_json, "print JSON");
  tevir::dds::DdsConfig status_dds;
  double status_timeout_s = 5.0;
  bool status_json = false;
  CLI::App* status =
      app.add_subcommand("status", "print a running server's heartbeat; exit 3 if none is heard");
  status->add_option("--domain", status_dds.domain_id, "DDS domain id");
  status->add_option("--tag", status_dds.tag, "DDS discovery tag (must match the server's)");
  status->add_option("--interface", status_dds.interface, "network interface (default lo)");
  status->add_option("--keystore", status_dds.keystore, "DDS Security keystore");
  status->add_option("--enclave", status_dds.enclave, "this client's enclave in the keystore");
  status->add_option("--timeout", status_timeout_s, "seconds to wait for a heartbeat");
  status->add_flag("--json", status_json, "print JSON, one line per server heard");
  CLI11_PARSE(app, argc, argv);

  try {
    if (*score) return Score(score_file);
    if (*status) return Status(status_dds, status_timeout_s, status_json);
    if (*bench_step) {
      spdlog::set_level(spdlog::level::warn);
      const nlohmann::json r = tevir::RunStepBench(step_options);
      if (step_json) {
        std::cout << r.dump() << "\n";
        return 0;
      }
      std::printf(
          "one step, %s views, %d torch thread(s): decode %.0f us, encode %.0f us alone / %.0f "
          "us in batches of %d, reward %.0f us: %.0f us (%.0f us batched)\n",
          r["encoding"].get<std::string>().c_str(), r["torch_threads"].get<int>(),
          r["decode_us"].get<double>(), r["encode_us"].get<double>(),
          r["encode_batched_us"].get<double>(), r["batch"].get<int>(), r["reward_us"].get<double>(),
          r["step_us"].get<double>(), r["step_batched_us"].get<double>());
      if (r.contains("encoder_mflop")) {
        std::printf(
            "encoder: %.1f MFLOP per step, %.1f GFLOP/s alone, %.1f batched; GEMM on this "
            "thread: %.1f GFLOP/s (1024^3), %.1f (the largest conv's im2col shape); decoder "
            "%.1f MFLOP per image\n",
            r["encoder_mflop"].get<double>(), r["encoder_gflops_alone"].get<double>(),
            r["encoder_gflops"].get<double>(), r["gemm_gflops"]["square_1024"].get<double>(),
            r["gemm_gflops"]["conv_shaped"].get<double>(),
            r["decoder_mflop_per_image"].get<double>());
      }
      return 0;
    }
    if (*bench) {
      spdlog::set_level(spdlog::level::warn);
      const nlohmann::json r = tevir::RunServerBench(bench_options);
      if (bench_json) {
        std::cout << r.dump() << "\n";
      } else {
        char plans[64] = "Plans not read";
        if (bench_options.read_plans) {
          std::snprintf(plans, sizeof(plans), "plan %.1f ms (%d plans)", r["plan_ms"].get<double>(),
                        r["plans"].get<int>());
        }
        std::printf(
            "%d workers, %.1f s: %.0f steps/s; reward latency p50 %.2f ms, p99 %.2f ms, p99.9 "
            "%.2f ms, max %.1f ms; first step of an episode p50 %.1f ms; %s; %d busy, %d "
            "errors; server %.2f cores, RSS %.0f MB\n",
            r["workers"].get<int>(), r["seconds"].get<double>(), r["steps_per_s"].get<double>(),
            r["p50_ms"].get<double>(), r["p99_ms"].get<double>(), r["p999_ms"].get<double>(),
            r["max_ms"].get<double>(), r["first_step_p50_ms"].get<double>(), plans,
            r["busy"].get<int>(), r["errors"].get<int>(), r["server"]["cpu_cores"].get<double>(),
            r["rss_mb"].get<double>());
      }
      return 0;
    }
    return Serve(config_path, log_level, serve_overrides);
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
}
