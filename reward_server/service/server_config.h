#pragma once

#include <map>
#include <string>
#include <vector>

#include "idl/dds_config.h"
#include "reward_server/core/reward_params.h"

namespace tevir {

/// Per-task reward defaults: the RewardParams plus the view weights by view name.
struct TaskDefaults {
  RewardParams params;
  std::map<std::string, double> weights;  ///< missing views fall back to the global default
};

/// The paper's per-task θ and view weights (its table of hyperparameters), keyed by task
/// name without the "-v2" suffix.
std::map<std::string, TaskDefaults> PaperTaskDefaults();

/// Everything tevir-server reads from its YAML config (docs/operations.md lists the keys).
/// Plain data with defaults; Validate() checks it once at start.
struct ServerConfig {
  std::string server_id = "tevir-server";
  dds::DdsConfig dds;

  /// Camera views every observation must carry, in this order.
  std::vector<std::string> views = {"left", "top", "close"};
  /// Image size the encoder takes, pixels.
  int image_width = 64;
  int image_height = 64;

  /// Encoder: "pixels" (non-learned) with the latent image side, or "vq" (the bundle's).
  std::string encoder = "pixels";
  int pixel_side = 16;
  /// "vq" only: encode observations with the bundle's fast encoder, distilled from its
  /// autoencoder (docs/model.md, "Fast encoder"); the bundle must have one.
  bool fast_encoder = false;
  /// "vq" only: encode observations as the autoencoder's latents before quantisation, z_e
  /// (docs/model.md, "Unquantised latents"); every plan frame stays a codebook latent, the
  /// first included (it is snapped). Not with fast_encoder.
  bool continuous_encoder = false;

  /// Plan source: "demo" (key frames of a recorded demonstration) or "diffusion" (the
  /// bundle's video model, seeded per episode; needs encoder "vq").
  std::string plan_source = "demo";
  int horizon = 8;
  /// DDIM steps and guidance of "diffusion"; <= 0 / < 0: the bundle's defaults.
  int ddim_steps = 0;
  double guidance = -1.0;

  /// The model bundle folder (docs/model.md) for "vq" and "diffusion".
  std::string bundle;

  /// The RND exploration term (β > 0): its sizes, and the folder its per-task state is saved
  /// to every rnd_save_every_s and at shutdown, and restored from at start ("" keeps nothing).
  std::string rnd_dir;
  /// Where each episode's plan latents and progress pointer are saved, so that a restarted
  /// server goes on with them (`state.dir`; "" keeps nothing: a restart makes a new plan).
  std::string state_dir;
  double rnd_save_every_s = 60.0;
  int rnd_hidden = 256;
  int rnd_output_dim = 64;
  double rnd_learning_rate = 1e-4;
  /// Task name -> demonstration folder; "" is the fallback for any task.
  std::map<std::string, std::string> demos;

  /// Scale-out: this server answers only the episodes whose ShardOf(key, shard_count) is
  /// shard_index (episode_key.h), so several servers on one domain share the episodes, each
  /// answered by exactly one. Every server of a domain must use the same shard_count.
  int shard_index = 0;
  int shard_count = 1;

  /// Threads that decode, encode and compute rewards. Episodes are pinned to one worker each.
  int workers = 2;
  /// Threads that generate plans, so that a plan (≈0.3 s with the default bundle) never holds
  /// up the rewards of other episodes on the same worker.
  int plan_workers = 1;
  /// How much nicer than the server's other threads its plan threads run (Linux, 0 to 19,
  /// added to the process's nice value as `nice -n` does). Above 0, a saturated CPU runs the
  /// reward workers' steps before plan work: steps wait less, first steps more
  /// (docs/operations.md, the `plan_nice` row). 0 leaves the plan threads as the others.
  int plan_nice = 0;
  /// Plans made together in one batch of the video model, from the episodes waiting at once.
  /// On a CPU thread a batch costs as much as its plans one by one (docs/BENCHMARKS.md) and
  /// makes the first of them wait for the last, so the default is 1; an accelerator gains.
  int plan_batch = 1;
  /// Observations a worker takes from its queue at once and encodes in one pass of the
  /// encoder (micro-batching across episodes); 1 encodes each alone. On a CPU thread the VQ
  /// encoder already runs at the GEMM rate for one observation, so batches gain nothing there
  /// (docs/BENCHMARKS.md, "Where a step's time goes") and the default is 1.
  int encode_batch = 1;
  /// How long a worker that found fewer than encode_batch observations waits for more before
  /// encoding them, in microseconds; 0 takes only what is already queued (no added latency).
  int encode_wait_us = 0;
  /// Limits that keep memory bounded (docs/operations.md).
  int max_episodes = 256;
  int max_queue_per_worker = 1024;
  int max_pending_per_episode = 64;
  double task_wait_s = 2.0;
  /// After a restart (a state folder that holds episodes at start), observations wait for
  /// their Tasks until this long after the start, and those of an episode the folder holds
  /// this long from their arrival: the restarted server gets the durable Tasks only once each
  /// Task writer has rediscovered it (with security after a handshake), every peer at once.
  double restart_task_wait_s = 30.0;
  double idle_timeout_s = 60.0;
  size_t max_image_bytes = 1 << 20;
  int ended_memory = 4096;  ///< ended episodes remembered (their keys), to answer late observations
  size_t max_name_bytes = 256;   ///< a source, task name or view name; longer: TOO_LARGE
  size_t max_text_bytes = 4096;  ///< an instruction; longer: TOO_LARGE

  double heartbeat_s = 1.0;
  std::string log_level = "info";

  /// Reward defaults for any task, then per task name.
  TaskDefaults defaults{RewardParams{}, {{"left", 1.0}, {"top", 1.0}, {"close", 1.0}}};
  std::map<std::string, TaskDefaults> tasks = PaperTaskDefaults();

  /// Throws InvalidArgument naming the first bad value.
  void Validate() const;

  /// The RewardParams and view weights (in `views` order) for `task_name`.
  RewardParams ParamsFor(const std::string& task_name) const;
  std::vector<double> WeightsFor(const std::string& task_name) const;
};

/// Reads a YAML config file; relative demo paths are resolved against the file's folder.
/// Keys absent from the file keep their defaults. Throws InvalidArgument with the file name
/// and key on a parse error, an unknown key, or a bad value.
ServerConfig LoadServerConfig(const std::string& path);

}  // namespace tevir
