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
  /// The workers read the Plans ("plan_ms"), as a viewer would; otherwise, as RL workers, they
  /// read only their Rewards and the server makes no plan images.
  bool read_plans = false;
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

/// What `tevir-server bench-step` does (docs/BENCHMARKS.md, "Where a step's time goes").
struct StepBenchOptions {
  std::string config_path = "reward_server/config/default.yaml";
  std::string encoding = "raw";  ///< views as raw or png
  int batch = 8;                 ///< observations encoded together (encode_batch)
  int runs = 300;                ///< timed observations per measurement
};

/// The CPU cost of one rewarded step inside the server, on the calling thread with the
/// config's models, split into decoding the views, encoding them (alone and in a micro-batch
/// of `batch` observations) and the reward core; with the encoder's FLOPs per step and the
/// GEMM rate of this thread (libtorch's matrix product), so the distance to the compute
/// limit is a number. The observations are the frames of a plan the config's plan source
/// makes from a drawn first frame. Returns microseconds per step ("decode_us", "encode_us",
/// "encode_batched_us", "reward_us", "step_us", "step_batched_us"), "encoder_mflop",
/// "encoder_gflops" (achieved, batched), "gemm_gflops" {"square_1024", "conv_shaped"} and
/// "decoder_mflop_per_image". Throws InvalidArgument for a bad config or options.
nlohmann::json RunStepBench(const StepBenchOptions& options);

}  // namespace tevir
