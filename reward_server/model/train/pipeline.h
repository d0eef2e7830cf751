#pragma once

#include <cstdint>
#include <ostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "reward_server/model/text_encoder.h"
#include "reward_server/model/video_diffusion.h"
#include "reward_server/model/vq_autoencoder.h"

namespace tevir {

/// Everything `tevir-train run` needs (docs/model.md, "Training pipeline"). Default() is the
/// shipped bundle's recipe; Tiny() runs in seconds for tests.
struct TrainConfig {
  std::string work_dir;  ///< checkpoints and stage outputs; a rerun resumes from here
  /// Expert dataset (docs/dataset.md); empty: the dataset stage collects one into
  /// work_dir/dataset with the sim (seeds first_seed .. first_seed + episodes − 1).
  std::string data_dir;
  std::string out_dir;  ///< where the finished bundle goes
  std::string paraphrases = "models/text/paraphrases.json";
  std::string name = "default";
  /// Which preset this is ("v1", "v2", "tiny"): the model card's reproduce command names it.
  /// Not part of Recipe(): the options themselves are.
  std::string preset = "v1";
  /// The options given on top of the preset (e.g. " --undone 60"), in the card's reproduce
  /// command beside it, so that the command gives this recipe and not the bare preset's.
  std::string preset_flags;
  /// Task names, or one group ("all", "single", "shared"; tevir-sim's); empty: "single".
  std::vector<std::string> tasks;
  int episodes = 30;
  uint64_t first_seed = 0;
  /// Wander frames per successful episode the dataset stage collects (`tevir-sim collect
  /// --wander`, docs/dataset.md): the encoder trains on them, the video model does not see
  /// them (its clips end at the success). 0: none (v1, v2).
  int collect_wander = 0;
  /// Undone frames per successful episode (`tevir-sim collect --undone`, docs/dataset.md):
  /// the reset scene again, the hand near the expert's at the success, the object not done.
  /// The encoder trains on them; the video model does not see them. 0: none (v1, v2, v3).
  int collect_undone = 0;
  /// Half the side of the undone frames' box around the success pose, metres.
  double collect_undone_spread = 0.15;
  std::vector<std::string> views = {"left", "top", "close"};
  int horizon = 8;
  uint64_t seed = 1;

  VqConfig vq;
  int vq_steps = 1500;
  int vq_batch = 32;
  int vq_stride = 2;  ///< every stride-th frame of every episode trains the autoencoder
  /// Reconstruction weight of the pixels that differ from their episode's first frame (the
  /// hand and what it moves): 1 + this; 0 is plain pixel MSE (model v1).
  double vq_moving_weight = 0.0;
  /// Model v3's state-metric term (docs/model.md, "Model v3"): the weight of the mean squared
  /// error between the cosine of two frames' latents (one episode, one view) and
  /// 1 − vq_pair_progress·|p_a − p_b| − vq_pair_hand·‖hand_a − hand_b‖, where p is the task
  /// joint's travel as a fraction of its travel by the success step (clipped to [0, 1]) and the
  /// hand's position is in metres. 0: off (v1, v2).
  double vq_pair_weight = 0.0;
  double vq_pair_progress = 0.3;
  double vq_pair_hand = 0.5;
  /// With the term on, a batch is this many (episode, view) groups of vq_batch / groups frames.
  int vq_pair_groups = 8;

  TextEncoderConfig text;
  int text_steps = 300;

  VideoUnetConfig unet;
  DiffusionConfig diffusion;
  int diffusion_steps = 4000;
  int diffusion_batch = 16;
  /// EMA warm-up: step n averages with decay min(ema_decay, (1 + n) / (10 + n)), so the
  /// initial weights fade within the first hundreds of steps (model v1: false, a constant decay).
  bool ema_warmup = false;
  SampleOptions sampler;  ///< recorded in the manifest as the bundle's default

  int checkpoint_every = 200;  ///< training steps between checkpoints
  int log_every = 50;
  int eval_episodes = 10;
  uint64_t eval_first_seed = 1000;

  /// Stop (after a checkpoint) once this many training steps ran in this call; −1: never.
  /// Interrupting and resuming gives the same weights as one run.
  int stop_after_steps = -1;

  /// The shipped default bundle's recipe (one of the versions below).
  static TrainConfig Default();
  /// Model v1: the eleven single-scene tasks, plain MSE, constant EMA decay, 4000 steps.
  static TrainConfig V1();
  /// Model v2 (docs/model.md, "Model v2"): all seventeen tasks (the shared scenes too),
  /// reconstruction weighted toward moving pixels, EMA warm-up, 5000 diffusion steps.
  static TrainConfig V2();
  /// Model v3 (docs/model.md, "Model v3"): v2 with the encoder's state-metric term, so the
  /// latent cosine follows the hand and the task's object.
  static TrainConfig V3();
  /// A recipe by name: "v1", "v2", "v3" or "default"; throws InvalidArgument otherwise.
  static TrainConfig Named(const std::string& name);
  static TrainConfig Tiny();
  /// The recipe (everything that changes the result), as recorded in the manifest.
  nlohmann::json Recipe() const;
  void Validate() const;
};

/// Runs dataset → encoder → text → diffusion → bundle → evaluation → card, skipping stages
/// that are done and resuming an interrupted one from its last checkpoint. Returns true when
/// the bundle is finished, false when it stopped early (stop_after_steps). Throws
/// InvalidArgument for a bad config or data, or when work_dir holds another recipe.
bool RunPipeline(const TrainConfig& config, std::ostream& log);

/// `tevir-train distill` (docs/model.md, "Fast encoder"): trains a FastEncoder to reproduce
/// the bundle's autoencoder before quantisation on the frames of an expert dataset, then
/// writes it into the bundle (fast_encoder.pt and the manifest's "fast_encoder" section, with
/// its held-out agreement with the teacher). Nothing else of the bundle changes.
struct DistillConfig {
  std::string bundle_dir;  ///< read, then fast_encoder.pt and the manifest section added
  std::string work_dir;    ///< checkpoints; a rerun resumes from here
  /// Expert dataset; empty: collect one into work_dir/dataset (tasks, episodes, first_seed).
  std::string data_dir;
  std::vector<std::string> tasks = {"all"};
  int episodes = 30;
  uint64_t first_seed = 0;
  std::vector<std::string> views = {"left", "top", "close"};
  int channels = 16;  ///< the fast encoder's width (docs/model.md, "Fast encoder": 16 or 32)
  int steps = 9000;
  int batch = 32;
  int stride = 1;  ///< every stride-th frame of every episode but each task's last
  double learning_rate = 1e-3;
  uint64_t seed = 1;
  int checkpoint_every = 200;
  int log_every = 50;
  int stop_after_steps = -1;  ///< as TrainConfig's
  /// Everything that changes the result, as recorded in work_dir and the manifest.
  nlohmann::json Recipe() const;
  void Validate() const;
};

/// Returns true when the bundle has its fast encoder, false when the step budget stopped the
/// run (rerun to resume). Throws InvalidArgument for a bad config, bundle or dataset, or when
/// work_dir holds another recipe.
bool RunDistill(const DistillConfig& config, std::ostream& log);

}  // namespace tevir
