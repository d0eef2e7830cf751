#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace tevir {

/// What `tevir-server bench` does (docs/BENCHMARKS.md, "Reward service").
struct ServerBenchOptions {
  std::string config_path = "reward_server/config/default.yaml";
  int workers = 8;        ///< simulated RL workers, each its own source, in lockstep
  double seconds = 10.0;  ///< how long the workers send
  int episode_steps = 100;
  /// DDS Security (docs/security.md): a keystore of scripts/make-keystore; the server and the
  /// workers take its `bench` enclave (one process, one identity). Empty: no security.
  std::string keystore;
};

/// Starts a tevir-server (in this process, on a private loopback domain, with the config's
/// models) and `workers` simulated RL workers that each play episodes of the drawn synthetic
/// scene in lockstep: send an observation, wait for its reward, send the next; for `seconds`,
/// and at least one whole episode each. Returns
/// {"workers", "seconds", "steps", "steps_per_s", "p50_ms", "p99_ms", "max_ms" (observation to
/// reward, every step but each episode's first), "first_step_p50_ms" (which includes the
/// plan), "plan_ms" (mean Plan.generation_s), "plans", "errors", "rss_mb" (this process,
/// server and clients)}. Throws InvalidArgument for bad options or config.
nlohmann::json RunServerBench(const ServerBenchOptions& options);

}  // namespace tevir
