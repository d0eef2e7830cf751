#include "reward_server/model/train/model_card.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "base/check.h"

namespace tevir {
namespace {

std::string Fixed(double v, int digits) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.*f", digits, v);
  return text;
}

std::string Minutes(double seconds) { return Fixed(seconds / 60.0, 1) + " min"; }

}  // namespace

std::string MachineDescription() {
  std::ifstream in("/proc/cpuinfo");
  std::string line, model = "unknown CPU";
  while (std::getline(in, line)) {
    if (line.rfind("model name", 0) == 0) {
      model = line.substr(line.find(':') + 2);
      break;
    }
  }
  return model + ", " + std::to_string(std::thread::hardware_concurrency()) + " cores";
}

void WriteModelCard(const std::string& dir, const nlohmann::json& manifest,
                    const nlohmann::json& metrics, double eval_s,
                    const std::string& preset_option) {
  const nlohmann::json& t = manifest.at("training");
  const nlohmann::json& recipe = t.at("recipe");
  const double dataset_s = t["dataset"].value("wall_s", 0.0);
  const double total_s = dataset_s + t["encoder"]["wall_s"].get<double>() +
                         t["text"]["wall_s"].get<double>() +
                         t["diffusion"]["wall_s"].get<double>() + eval_s;
  std::ostringstream md;
  md << "# Model card: " << manifest.value("name", "bundle") << "\n\n"
     << "Written by `tevir-train run` (docs/model.md) when it finished this bundle. Everything "
        "below comes from the training run itself.\n\n"
     << "## What it is\n\n"
     << "- Id `" << manifest.value("name", "") << "`, bundle format version "
     << manifest.at("version") << ", horizon H = " << manifest.at("horizon") << ", views "
     << manifest.at("views").dump() << ", " << manifest.at("image_size") << "×"
     << manifest.at("image_size") << " RGB.\n"
     << "- Image autoencoder: VQ, " << manifest["encoder"]["channels"] << " channels, latent "
     << manifest["latent"]["grid"] << "×" << manifest["latent"]["grid"] << "×"
     << manifest["latent"]["channels"] << ", codebook " << manifest["encoder"]["codebook_size"]
     << ", " << manifest["encoder"]["parameters"] << " parameters.\n"
     << "- Text encoder: bag of words + MLP, vocabulary " << manifest["text"]["vocabulary"].size()
     << " words, embedding " << manifest["text"]["dim"] << ".\n"
     << "- Video model: factorised space-time U-Net, base " << manifest["video"]["base_channels"]
     << " channels, " << manifest["video"]["parameters"] << " parameters, v-prediction, cosine "
     << "schedule of " << manifest["video"]["train_timesteps"] << " steps; default sampler DDIM "
     << manifest["sampler"]["ddim_steps"] << " steps, guidance " << manifest["sampler"]["guidance"]
     << ".\n\n"
     << "## Data\n\n"
     << "- " << t["data"]["episodes"] << " episodes from " << t["data"]["source"].get<std::string>()
     << ", seeds " << t["data"]["seeds"].front() << "–" << t["data"]["seeds"].back()
     << " of every task; 8 key frames per episode from frame 0 to the success step.\n"
     << "- Instructions: the training paraphrases of `models/text/paraphrases.json`; the held-out "
        "ones are used only by the evaluation.\n\n"
     << "## Training\n\n"
     << "Machine: " << MachineDescription() << ", CPU only. Seed " << recipe["seed"] << ".\n\n"
     << "| stage | steps | batch | wall time | result |\n|---|---|---|---|---|\n"
     << "| image autoencoder | " << t["encoder"]["steps"] << " | " << recipe["encoder"]["batch"]
     << " | " << Minutes(t["encoder"]["wall_s"].get<double>()) << " | held-out PSNR "
     << Fixed(t["encoder"]["heldout_psnr_db"].get<double>(), 2) << " dB |\n"
     << "| text encoder | " << t["text"]["steps"] << " | all | "
     << Minutes(t["text"]["wall_s"].get<double>()) << " | held-out paraphrases classified "
     << Fixed(100 * t["text"]["heldout_accuracy"].get<double>(), 1) << "% |\n"
     << "| video diffusion | " << t["diffusion"]["steps"] << " | " << recipe["diffusion"]["batch"]
     << " | " << Minutes(t["diffusion"]["wall_s"].get<double>()) << " | loss "
     << Fixed(t["diffusion"]["first_loss"].get<double>(), 3) << " → "
     << Fixed(t["diffusion"]["final_loss_mean100"].get<double>(), 3) << " (mean of last 100) |\n\n"
     << "Loss curves: `card/encoder-loss.png`, `card/text-loss.png`, `card/diffusion-loss.png`.\n\n"
     << "Reproduce from scratch: `build/bin/tevir-train run " << preset_option
     << " --work DIR --out " << dir
     << "` (seed and sizes are in `manifest.json` under `training.recipe`; docs/model.md). "
     << "On this machine the stages took " << Minutes(total_s) << " in all (dataset "
     << Minutes(dataset_s) << ", evaluation " << Minutes(eval_s) << ").\n\n"
     << "## Evaluation\n\n"
     << "`tevir-train eval`: " << metrics.value("episodes_per_task", 0)
     << " held-out seeds per task (from " << metrics.value("first_seed", 0)
     << "), conditioned on held-out paraphrases. Latent cosine to the real expert key frames, "
        "mean over frames 1..7, against repeating the first frame and the task's mean expert "
        "key frames; PSNR after decoding (dB).\n\n"
     << "| task | model cos | repeat-first cos | mean-expert cos | model PSNR | repeat-first PSNR "
        "| mean-expert PSNR |\n|---|---|---|---|---|---|---|\n";
  for (const auto& [task, m] : metrics.at("tasks").items()) {
    md << "| " << task << " | " << Fixed(m["model_cosine"].get<double>(), 3) << " | "
       << Fixed(m["repeat_first_cosine"].get<double>(), 3) << " | "
       << Fixed(m["mean_expert_cosine"].get<double>(), 3) << " | "
       << Fixed(m["model_psnr"].get<double>(), 2) << " | "
       << Fixed(m["repeat_first_psnr"].get<double>(), 2) << " | "
       << Fixed(m["mean_expert_psnr"].get<double>(), 2) << " |\n";
  }
  const nlohmann::json& o = metrics.at("overall");
  md << "| **overall** | " << Fixed(o["model_cosine"].get<double>(), 3) << " | "
     << Fixed(o["repeat_first_cosine"].get<double>(), 3) << " | "
     << Fixed(o["mean_expert_cosine"].get<double>(), 3) << " | "
     << Fixed(o["model_psnr"].get<double>(), 2) << " | "
     << Fixed(o["repeat_first_psnr"].get<double>(), 2) << " | "
     << Fixed(o["mean_expert_psnr"].get<double>(), 2) << " |\n\n"
     << "The model beats both baselines in cosine on " << o["tasks_beating_both"] << " of "
     << metrics.at("tasks").size() << " tasks. Plan generation during the evaluation: mean "
     << Fixed(o["plan_ms"].get<double>(), 1) << " ms (sampling and decoding).\n\n"
     << "Contact sheets (real key frames above generated ones): `card/contact-<task>.png`.\n";
  std::ofstream out(std::filesystem::path(dir) / "README.md");
  out << md.str();
  TEVIR_THROW_UNLESS(out.good(), "cannot write ", dir, "/README.md");
}

}  // namespace tevir
