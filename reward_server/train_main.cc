// tevir-train: the model pipeline (docs/model.md).
//
//   tevir-train run --work DIR --out BUNDLE [--data DATASET] [--tiny] [--seed S] ...
//       dataset → image autoencoder → text encoder → video diffusion → bundle → evaluation,
//       resumable: rerun the same command after an interruption.
//   tevir-train eval --bundle DIR --out DIR [--first-seed 1000] [--episodes 10] [--tasks ...]
//       generated key frames against the real expert's on held-out seeds and paraphrases.
//   tevir-train bench --bundle DIR [--runs 20] [--batch 1] [--ddim-steps N] [--json]
//       plan generation time (encode the first observation, sample, decode).
//   tevir-train calibrate --bundle DIR --out DIR [--first-seed 0] [--episodes 10] [--data D]
//       [--weights left=0,top=1,close=1] [--success-gap 0.5]
//       suggests θ per task for the bundle's plans from expert episodes (a server `tasks:` block).
//   tevir-train distill --bundle DIR --work DIR [--data D] [--steps 9000] [--channels 16]
//       a fast image encoder distilled from the bundle's autoencoder, written into the bundle
//       (resumable).
//   tevir-train project --bundle DIR --data D --out FILE.proj [--dims 32] [--bins 8]
//       a phase projection of the latents fitted on expert episodes (docs/model.md).

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "base/check.h"
#include "reward_server/core/string_list.h"
#include "reward_server/model/train/calibration.h"
#include "reward_server/model/train/evaluation.h"
#include "reward_server/model/train/pipeline.h"
#include "reward_server/model/train/projection_fit.h"

namespace {

// For eval and calibrate, "all" (or nothing) means the bundle's own tasks. Other lists
// ("shared", "single", names) go on to where names are checked: tevir-sim when it collects,
// the dataset or the bundle otherwise. `run` passes its list on as given (a group such as
// "all" or "single" goes to tevir-sim collect), and without --tasks keeps the recipe's.
std::vector<std::string> ParseTasks(const std::string& spec) {
  if (spec.empty() || spec == "all") return {};
  return tevir::SplitList(spec);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"tevir-train: trains and evaluates TeViR model bundles"};
  app.require_subcommand(1);

  auto* run = app.add_subcommand("run", "train a bundle (resumable)");
  std::string work, out, data, tasks, paraphrases = "models/text/paraphrases.json";
  bool tiny = false;
  std::string recipe = "default";
  int64_t seed = -1, vq_steps = -1, diffusion_steps = -1, episodes = -1, eval_episodes = -1,
          stop_after = -1;
  run->add_option("--work", work, "checkpoints and stage outputs")->required();
  run->add_option("--out", out, "the finished bundle folder")->required();
  run->add_option("--data", data, "an existing expert dataset (default: collect one)");
  run->add_option("--tasks", tasks, "all or a comma-separated list");
  run->add_option("--paraphrases", paraphrases, "instructions file");
  run->add_flag("--tiny", tiny, "the seconds-long preset for tests");
  run->add_option("--recipe", recipe, "v1, v2, v3 or default (the shipped bundle's)")
      ->check(CLI::IsMember({"v1", "v2", "v3", "default"}));
  run->add_option("--seed", seed, "training seed");
  run->add_option("--episodes", episodes, "expert episodes per task to collect");
  run->add_option("--encoder-steps", vq_steps, "image autoencoder steps");
  run->add_option("--diffusion-steps", diffusion_steps, "video model steps");
  run->add_option("--eval-episodes", eval_episodes, "held-out episodes per task");
  double pair_weight = -1;
  int64_t wander = -1;
  run->add_option("--pair-weight", pair_weight,
                  "the encoder's state-metric weight (0: off; default: the recipe's)")
      ->check(CLI::NonNegativeNumber);
  run->add_option("--wander", wander,
                  "wander frames per collected expert episode (0: none; default: the recipe's)")
      ->check(CLI::NonNegativeNumber);
  int64_t undone = -1;
  run->add_option("--undone", undone,
                  "undone frames per collected expert episode (0: none; default: the recipe's)")
      ->check(CLI::NonNegativeNumber);
  double undone_spread = -1;
  run->add_option("--undone-spread", undone_spread,
                  "half the side of the undone frames' box, metres (default: the recipe's)")
      ->check(CLI::PositiveNumber);
  double pair_progress = -1, pair_hand = -1;
  run->add_option("--pair-progress", pair_progress,
                  "the pair term's fall per unit of the object's progress (default: the recipe's)")
      ->check(CLI::NonNegativeNumber);
  run->add_option("--pair-hand", pair_hand,
                  "the pair term's fall per metre between the hands (default: the recipe's)")
      ->check(CLI::NonNegativeNumber);
  run->add_option("--stop-after-steps", stop_after,
                  "stop after this many training steps (a checkpoint; rerun to resume)");

  auto* eval = app.add_subcommand("eval", "evaluate a bundle on held-out seeds and paraphrases");
  tevir::EvalOptions eo;
  std::string eval_tasks;
  bool train_text = false;
  eval->add_option("--bundle", eo.bundle_dir, "bundle folder")->required();
  eval->add_option("--out", eo.out_dir, "output folder")->required();
  eval->add_option("--first-seed", eo.first_seed, "first held-out seed");
  eval->add_option("--episodes", eo.episodes, "episodes per task");
  eval->add_option("--calibration", eo.calibration,
                   "a calibrate run's calibration.json: its θ replace the manifest's");
  bool single_theta = false;
  eval->add_flag("--single-theta", single_theta,
                 "with --calibration: one θ per task, not the per-frame θ_h");
  eval->add_option("--tasks", eval_tasks, "all or a comma-separated list");
  eval->add_option("--data", eo.data_dir, "an existing dataset of the held-out seeds");
  eval->add_option("--paraphrases", eo.paraphrases, "instructions file");
  eval->add_flag("--paper-text", train_text, "condition on the paper's instruction instead");
  eval->add_option("--ddim-steps", eo.ddim_steps, "sampler steps (default: the bundle's)");
  eval->add_option("--noise-seed-offset", eo.noise_seed_offset,
                   "added to each episode's noise seed (another draw of the plans)");
  eval->add_flag("--fast-encoder", eo.fast_encoder,
                 "encode frames with the bundle's fast encoder (tevir-train distill)");

  auto* bench = app.add_subcommand("bench", "time plan generation");
  tevir::PlanBenchOptions bo;
  bool json = false;
  bench->add_option("--bundle", bo.bundle_dir, "bundle folder")->required();
  bench->add_option("--runs", bo.runs, "timed batches");
  bench->add_option("--batch", bo.batch, "plans made together (episodes waiting at once)");
  bench->add_option("--ddim-steps", bo.ddim_steps, "sampler steps (default: the bundle's)");
  bench->add_option("--guidance", bo.guidance, "guidance weight (default: the bundle's)");
  bench->add_flag("--json", json, "print JSON");

  auto* cal = app.add_subcommand("calibrate", "suggest θ per task from expert episodes");
  tevir::CalibrationOptions co;
  std::string cal_tasks;
  cal->add_option("--bundle", co.bundle_dir, "bundle folder")->required();
  cal->add_option("--out", co.out_dir, "output folder (calibration.json, tasks.yaml)")->required();
  cal->add_option("--first-seed", co.first_seed, "first seed of the expert episodes");
  cal->add_option("--episodes", co.episodes, "episodes per task");
  cal->add_option("--tasks", cal_tasks, "all or a comma-separated list");
  cal->add_option("--key-quantile", co.key_quantile,
                  "θ_h: this quantile of the similarity to frame h by its key frame's step");
  cal->add_option("--reach-quantile", co.reach_quantile,
                  "θ_h is capped at this quantile of frame h's reach (0: the lowest) ...");
  cal->add_option("--reach-margin", co.reach_margin, "... minus this margin");
  cal->add_option("--success-gap", co.success_gap,
                  "θ_7 this far up the gap from the start's similarity to the expert's reach "
                  "(0.5: the middle)");
  cal->add_option("--data", co.data_dir, "an existing expert dataset");
  cal->add_option("--ddim-steps", co.ddim_steps,
                  "sampler steps of the plans (default: the bundle's; use the server's)");
  cal->add_flag("--fast-encoder", co.fast_encoder,
                "encode frames with the bundle's fast encoder (for encoder.fast)");
  cal->add_flag("--continuous", co.continuous,
                "compare latents before quantisation (for encoder.continuous)")
      ->excludes("--fast-encoder");
  cal->add_flag("--centred", co.centred,
                "compare latents centred on the plan's mean (the reward's `centred`)");
  cal->add_option("--projection", co.projection,
                  "compare latents through this .proj file (the reward's `projection`)");
  std::string cal_weights;
  cal->add_option("--weights", cal_weights,
                  "view weights of σ, e.g. left=0,top=1,close=1 (the reward's `weights`; "
                  "default: equal)");

  auto* proj = app.add_subcommand(
      "project", "fit a phase projection of the latents on expert episodes (docs/model.md)");
  tevir::ProjectionFitOptions po;
  std::string proj_tasks;
  proj->add_option("--bundle", po.bundle_dir, "bundle folder")->required();
  proj->add_option("--data", po.data_dir, "an expert dataset (tevir-sim collect)")->required();
  proj->add_option("--out", po.out_path, "the .proj file to write")->required();
  proj->add_option("--tasks", proj_tasks, "all or a comma-separated list");
  proj->add_option("--episodes", po.episodes, "at most this many episodes per task");
  proj->add_option("--bins", po.fit.bins, "phases per episode");
  proj->add_option("--dims", po.fit.dims, "output dimensions per view");
  proj->add_option("--ridge", po.fit.ridge, "within-phase scatter regulariser");
  proj->add_flag("--fast-encoder", po.fast_encoder, "encode with the bundle's fast encoder");

  auto* distill = app.add_subcommand(
      "distill", "distil a fast image encoder from the bundle's autoencoder (resumable)");
  tevir::DistillConfig dc;
  std::string distill_tasks = "all";
  distill->add_option("--bundle", dc.bundle_dir, "bundle folder (the encoder is added to it)")
      ->required();
  distill->add_option("--work", dc.work_dir, "checkpoints and the collected dataset")->required();
  distill->add_option("--data", dc.data_dir, "an existing expert dataset (default: collect one)");
  distill->add_option("--tasks", distill_tasks, "all or a comma-separated list (to collect)");
  distill->add_option("--episodes", dc.episodes, "expert episodes per task to collect");
  distill->add_option("--channels", dc.channels, "the fast encoder's width");
  distill->add_option("--steps", dc.steps, "training steps");
  distill->add_option("--batch", dc.batch, "images per step");
  distill->add_option("--stride", dc.stride, "every stride-th frame trains");
  distill->add_option("--seed", dc.seed, "initialisation and sampling seed");
  distill->add_option("--stop-after-steps", dc.stop_after_steps,
                      "stop after this many training steps (a checkpoint; rerun to resume)");

  CLI11_PARSE(app, argc, argv);
  try {
    if (*run) {
      tevir::TrainConfig c = tiny ? tevir::TrainConfig::Tiny() : tevir::TrainConfig::Named(recipe);
      c.work_dir = work;
      c.out_dir = out;
      c.data_dir = data;
      c.paraphrases = paraphrases;
      if (!tasks.empty()) c.tasks = tevir::SplitList(tasks);
      if (seed >= 0) c.seed = static_cast<uint64_t>(seed);
      if (episodes > 0) c.episodes = static_cast<int>(episodes);
      if (vq_steps > 0) c.vq_steps = static_cast<int>(vq_steps);
      if (diffusion_steps > 0) c.diffusion_steps = static_cast<int>(diffusion_steps);
      if (eval_episodes > 0) c.eval_episodes = static_cast<int>(eval_episodes);
      if (pair_weight >= 0) c.vq_pair_weight = pair_weight;
      if (wander >= 0) c.collect_wander = static_cast<int>(wander);
      if (undone >= 0) c.collect_undone = static_cast<int>(undone);
      if (undone_spread > 0) c.collect_undone_spread = undone_spread;
      if (pair_progress >= 0) c.vq_pair_progress = pair_progress;
      if (pair_hand >= 0) c.vq_pair_hand = pair_hand;
      // The model card's reproduce command: every option that changes the recipe, as given.
      for (const char* name : {"--tasks", "--seed", "--episodes", "--encoder-steps",
                               "--diffusion-steps", "--eval-episodes", "--pair-weight", "--wander",
                               "--undone", "--undone-spread", "--pair-progress", "--pair-hand"}) {
        if (run->count(name) > 0) {
          c.preset_flags +=
              std::string(" ") + name + " " + run->get_option(name)->as<std::string>();
        }
      }
      c.stop_after_steps = static_cast<int>(stop_after);
      const bool finished = tevir::RunPipeline(c, std::cout);
      if (!finished) {
        std::cout << "stopped after " << stop_after << " steps; rerun the same command to resume\n";
        return 3;
      }
      return 0;
    }
    if (*eval) {
      eo.tasks = ParseTasks(eval_tasks);
      eo.per_frame_theta = !single_theta;
      eo.heldout_text = !train_text;
      tevir::EvaluateBundle(eo, std::cout);
      std::cout << "metrics in " << eo.out_dir << "/metrics.json\n";
      return 0;
    }
    if (*distill) {
      dc.tasks = tevir::SplitList(distill_tasks);
      if (!tevir::RunDistill(dc, std::cout)) {
        std::cout << "stopped after " << dc.stop_after_steps
                  << " steps; rerun the same command to resume\n";
        return 3;
      }
      return 0;
    }
    if (*proj) {
      po.tasks = ParseTasks(proj_tasks);
      const nlohmann::json r = tevir::FitProjectionFromData(po, std::cout);
      std::ofstream(po.out_path + ".json") << r.dump(1) << "\n";
      std::cout << "wrote " << po.out_path << " and " << po.out_path << ".json\n";
      return 0;
    }
    if (*cal) {
      co.tasks = ParseTasks(cal_tasks);
      co.weights = tevir::ParseViewWeights(cal_weights);
      tevir::CalibrateTheta(co, std::cout);
      std::cout << "wrote " << co.out_dir << "/calibration.json and " << co.out_dir
                << "/tasks.yaml\n";
      return 0;
    }
    const nlohmann::json r = tevir::BenchmarkPlan(bo);
    if (json) {
      std::cout << r.dump() << "\n";
    } else {
      std::printf(
          "plan generation (%s, %d runs of %d plans, DDIM %d steps, guidance %.1f):\n"
          "  per batch: encode %.1f ms, sample %.1f ms, decode %.1f ms: %.1f ms (max %.1f)\n"
          "  per plan: %.1f ms, %.2f plans/s\n",
          bo.bundle_dir.c_str(), bo.runs, bo.batch, r["ddim_steps"].get<int>(),
          r["guidance"].get<double>(), r["encode_ms"].get<double>(), r["sample_ms"].get<double>(),
          r["decode_ms"].get<double>(), r["batch_ms"].get<double>(),
          r["batch_ms_max"].get<double>(), r["plan_ms"].get<double>(),
          r["plans_per_s"].get<double>());
    }
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "tevir-train: " << e.what() << "\n";
    return 2;
  }
}
