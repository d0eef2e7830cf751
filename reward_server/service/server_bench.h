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
  std::string encoding = "raw";  ///< views as raw, png or jpeg
  double rate_hz = 0.0;          ///< 0: lockstep; else open loop at this rate per worker
  /// The load generator to run; empty: $TEVIR_LOAD_BIN, else the tevir-load beside this program.
  std::string load_bin;
  /// DDS Security (docs/security.md): a keystore of scripts/make-keystore; the server and the
  /// workers take its `bench` enclave (one process, one identity). Empty: no security.
  std::string keystore;
};

/// Starts a tevir-server (in this process, on a private loopback domain, with the config's
/// models) and runs tevir-load against it as a process of its own (clients/load/): `workers`
/// simulated RL workers that each play episodes of the drawn synthetic scene, in lockstep (send
/// an observation, wait for its reward, send the next) unless `rate_hz` is set; for `seconds`,
/// and at least one whole episode each. Returns tevir-load's figures (clients/load/
/// load_generator.h: "steps_per_s", "p50_ms", "p99_ms", "p999_ms", "max_ms",
/// "first_step_p50_ms", "plan_ms", "plans", "busy", "lost", "server" {"cpu_cores", ...}, ...)
/// with "errors" the count of answers other than OK and BUSY plus steps never answered,
/// "error_counts" those by status, and "rss_mb" the server's peak resident memory. Throws
/// InvalidArgument for bad options or config, or when tevir-load cannot run.
nlohmann::json RunServerBench(const ServerBenchOptions& options);

}  // namespace tevir
