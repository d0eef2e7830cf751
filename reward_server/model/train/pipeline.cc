#include "reward_server/model/train/pipeline.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iomanip>
#include <iterator>
#include <map>
#include <random>
#include <sstream>
#include <thread>

#include "base/check.h"
#include "reward_server/model/bundle.h"
#include "reward_server/model/paraphrases.h"
#include "reward_server/model/train/evaluation.h"
#include "reward_server/model/train/expert_dataset.h"
#include "reward_server/model/train/loss_plot.h"
#include "reward_server/model/train/model_card.h"

namespace tevir {
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::steady_clock;

// The mean of the last min(n, size) values (0 for none): a loss's recent level.
double MeanOfLast(const std::vector<double>& values, size_t n) {
  n = std::min(n, values.size());
  double sum = 0;
  for (size_t i = values.size() - n; i < values.size(); ++i) sum += values[i];
  return n > 0 ? sum / static_cast<double>(n) : 0.0;
}

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

nlohmann::json ReadJson(const fs::path& path) {
  std::ifstream in(path);
  TEVIR_THROW_UNLESS(in.good(), "cannot read ", path.string());
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    TEVIR_THROW_UNLESS(false, path.string(), " is not JSON: ", e.what());
  }
  return {};
}

// Writes through a temporary file and a rename, so a kill leaves the old or the new file.
void WriteJson(const fs::path& path, const nlohmann::json& j) {
  const fs::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp);
    out << j.dump(1) << "\n";
    TEVIR_THROW_UNLESS(out.good(), "cannot write ", tmp.string());
  }
  fs::rename(tmp, path);
}

// A deterministic generator per (seed, stage, step): resuming draws exactly what one
// uninterrupted run would have drawn.
std::mt19937_64 StepRng(uint64_t seed, uint64_t stage, uint64_t step) {
  std::seed_seq seq{static_cast<uint32_t>(seed), static_cast<uint32_t>(seed >> 32),
                    static_cast<uint32_t>(stage), static_cast<uint32_t>(step)};
  return std::mt19937_64(seq);
}

uint64_t StepSeed(uint64_t seed, uint64_t stage, uint64_t step) {
  return StepRng(seed, stage, step)();
}

std::string Eta(double seconds) {
  char text[32];
  if (seconds >= 60) {
    std::snprintf(text, sizeof(text), "%dm%02ds", static_cast<int>(seconds) / 60,
                  static_cast<int>(seconds) % 60);
  } else {
    std::snprintf(text, sizeof(text), "%.0fs", seconds);
  }
  return text;
}

// Progress and checkpoint bookkeeping of one training stage (work_dir/<stage>/state.json).
struct StageState {
  int step = 0;
  std::vector<double> losses;
  double wall_s = 0.0;
  nlohmann::json ToJson() const { return {{"step", step}, {"losses", losses}, {"wall_s", wall_s}}; }
  static StageState FromJson(const nlohmann::json& j) {
    StageState s;
    s.step = j.at("step").get<int>();
    s.losses = j.at("losses").get<std::vector<double>>();
    s.wall_s = j.at("wall_s").get<double>();
    return s;
  }
};

// True when `tasks` is one of tevir-sim's groups rather than task names.
bool IsTaskGroup(const std::vector<std::string>& tasks) {
  return tasks.size() == 1 && (tasks[0] == "all" || tasks[0] == "single" || tasks[0] == "shared");
}

struct Pipeline {
  const TrainConfig& config;
  std::ostream& log;
  std::vector<std::string> tasks;
  /// The paraphrase entry of each task (ParaphraseKey) and the text classes: the distinct
  /// entries in task order. For single-scene tasks both are the tasks themselves; a
  /// shared-scene task shares its skill's class.
  std::map<std::string, std::string> skill;
  std::vector<std::string> classes;
  fs::path work;
  int steps_this_run = 0;

  bool Budget() const {
    return config.stop_after_steps < 0 || steps_this_run < config.stop_after_steps;
  }
  bool Done(const std::string& stage) const { return fs::exists(work / stage / "done.json"); }
  void MarkDone(const std::string& stage, const nlohmann::json& summary) const {
    WriteJson(work / stage / "done.json", summary);
  }

  std::string DataDir() const {
    return config.data_dir.empty() ? (work / "dataset").string() : config.data_dir;
  }

  // The loop both learned stages share: steps `train_step(step)` from state->step to `total`,
  // logs the mean loss of the last log_every steps with the rate and ETA, and checkpoints every
  // checkpoint_every steps and at the end: `save` writes the model and optimiser files it is
  // given (temporaries, renamed into place), then state.json, last, says they are complete.
  // Returns false when the run's step budget stopped the stage (after a checkpoint).
  bool TrainStage(const std::string& stage, const std::string& loss_name, int total,
                  StageState* state, const std::function<double(int)>& train_step,
                  const std::function<void(const fs::path&, const fs::path&)>& save) {
    const fs::path dir = work / stage;
    const auto checkpoint = [&] {
      save(dir / "model.pt.tmp", dir / "optimizer.pt.tmp");
      fs::rename(dir / "model.pt.tmp", dir / "model.pt");
      fs::rename(dir / "optimizer.pt.tmp", dir / "optimizer.pt");
      WriteJson(dir / "state.json", state->ToJson());
    };
    auto mark = Clock::now();
    const auto run_start = Clock::now();
    const int run_first = state->step;
    while (state->step < total) {
      if (!Budget()) {
        state->wall_s += Seconds(mark);
        checkpoint();
        return false;
      }
      state->losses.push_back(train_step(state->step));
      ++state->step;
      ++steps_this_run;
      if (state->step % config.log_every == 0 || state->step == total) {
        const double rate = (state->step - run_first) / std::max(1e-9, Seconds(run_start));
        const double recent = MeanOfLast(state->losses, static_cast<size_t>(config.log_every));
        log << "[" << stage << "] step " << state->step << "/" << total << " " << loss_name << " "
            << recent << " (" << rate << " steps/s, eta "
            << Eta((total - state->step) / std::max(rate, 1e-9)) << ")\n"
            << std::flush;
      }
      if (state->step % config.checkpoint_every == 0) {
        state->wall_s += Seconds(mark);
        mark = Clock::now();
        checkpoint();
      }
    }
    state->wall_s += Seconds(mark);
    checkpoint();
    return true;
  }

  // Stage 1: the expert dataset, collected by tevir-sim unless given (docs/dataset.md).
  void Dataset() {
    if (!config.data_dir.empty() || Done("dataset")) return;
    log << "[dataset] collecting " << config.episodes << " expert episodes of "
        << (config.tasks.empty()        ? std::string("the single-scene tasks")
            : IsTaskGroup(config.tasks) ? "the '" + config.tasks[0] + "' tasks"
                                        : std::to_string(config.tasks.size()) + " tasks")
        << " into " << DataDir() << " with " << SimProgram() << "\n"
        << std::flush;
    const auto start = Clock::now();
    CollectWithSim(config.tasks, config.episodes, config.first_seed, config.vq.image_size,
                   DataDir(), config.collect_wander, config.collect_undone,
                   config.collect_undone_spread);
    nlohmann::json j = {{"wall_s", Seconds(start)}};
    const std::vector<std::string> collected = DatasetTasks(DataDir());
    for (const std::string& task : collected)
      j["tasks"][task] = {{"episodes", 0}, {"successes", 0}, {"frames", 0}};
    for (const ExpertEpisode& e : ListExpertDataset(DataDir(), collected)) {
      nlohmann::json& t = j["tasks"][e.task];
      t["episodes"] = t["episodes"].get<int>() + 1;
      t["successes"] = t["successes"].get<int>() + (e.success_step >= 0 ? 1 : 0);
      t["frames"] = t["frames"].get<int>() + e.steps;
    }
    MarkDone("dataset", j);
  }

  // Stage 2: the image autoencoder. Trains on every episode but the last of each task, whose
  // frames measure the reconstruction PSNR.
  std::shared_ptr<VqAutoencoder> Encoder(const std::vector<ExpertEpisode>& episodes) {
    const fs::path dir = work / "encoder";
    fs::create_directories(dir);
    if (Done("encoder"))
      return std::make_shared<VqAutoencoder>(VqAutoencoder::Load((dir / "model.pt").string()));
    std::vector<RgbImage> train, heldout;
    // train_reference[i]: the index in `train` of image i's episode's first frame of its view
    // (LoadFrames gives frame 0's views first, then every stride-th frame's, view by view).
    std::vector<size_t> train_reference;
    // With the pair term: each training image's (episode, view) group and its state.
    const bool pairs = config.vq_pair_weight > 0;
    std::vector<size_t> train_group;
    std::vector<std::vector<size_t>> groups;
    std::vector<FrameState> train_state;
    for (size_t i = 0; i < episodes.size(); ++i) {
      const bool last_of_task =
          i + 1 == episodes.size() || episodes[i + 1].task != episodes[i].task;
      const bool first_of_task = i == 0 || episodes[i - 1].task != episodes[i].task;
      auto frames = LoadFrames(episodes[i], config.views, config.vq_stride);
      const bool held = last_of_task && !first_of_task;
      auto& into = held ? heldout : train;
      const size_t base = into.size();
      for (size_t k = 0; k < frames.size() && !held; ++k)
        train_reference.push_back(base + k % config.views.size());
      if (pairs && !held) {
        const std::vector<FrameState> states = EpisodeStates(episodes[i]);
        const size_t first_group = groups.size();
        groups.resize(groups.size() + config.views.size());
        for (size_t k = 0; k < frames.size(); ++k) {
          const size_t t = (k / config.views.size()) * static_cast<size_t>(config.vq_stride);
          const size_t g = first_group + k % config.views.size();
          groups[g].push_back(base + k);
          train_group.push_back(g);
          train_state.push_back(states[t]);
        }
      }
      std::move(frames.begin(), frames.end(), std::back_inserter(into));
    }
    if (heldout.empty()) heldout = train;
    log << "[encoder] " << train.size() << " training images, " << heldout.size()
        << " held-out images\n";
    StageState state;
    std::shared_ptr<VqAutoencoder> model;
    std::vector<double> pair_losses;
    if (fs::exists(dir / "state.json")) {
      state = StageState::FromJson(ReadJson(dir / "state.json"));
      model = std::make_shared<VqAutoencoder>(VqAutoencoder::Load((dir / "model.pt").string()));
      model->LoadOptimizer((dir / "optimizer.pt").string());
      log << "[encoder] resuming at step " << state.step << "\n";
    } else {
      model = std::make_shared<VqAutoencoder>(config.vq, config.seed);
      log << "[encoder] " << model->parameter_count() << " parameters\n";
    }
    const bool finished = TrainStage(
        "encoder", "reconstruction", config.vq_steps, &state,
        [&](int step) {
          auto rng = StepRng(config.seed, 2, static_cast<uint64_t>(step));
          std::uniform_int_distribution<size_t> pick(0, train.size() - 1);
          std::vector<const RgbImage*> batch;
          std::vector<const RgbImage*> reference;
          if (!pairs) {
            for (int b = 0; b < config.vq_batch; ++b) {
              const size_t i = pick(rng);
              batch.push_back(&train[i]);
              reference.push_back(&train[train_reference[i]]);
            }
            return model->TrainStep(batch, reference, config.vq_moving_weight).reconstruction;
          }
          // Groups of frames of one episode and view: a uniform image, then more of its group;
          // every two frames of a group are a pair.
          std::vector<size_t> chosen;
          std::vector<LatentPair> latent_pairs;
          const int per_group = config.vq_batch / config.vq_pair_groups;
          for (int g = 0; g < config.vq_pair_groups; ++g) {
            const size_t first = pick(rng);
            const std::vector<size_t>& members = groups[train_group[first]];
            std::uniform_int_distribution<size_t> member(0, members.size() - 1);
            const int start = static_cast<int>(chosen.size());
            chosen.push_back(first);
            for (int k = 1; k < per_group; ++k) chosen.push_back(members[member(rng)]);
            for (int a = start; a < start + per_group; ++a) {
              for (int b = a + 1; b < start + per_group; ++b) {
                latent_pairs.push_back({a, b,
                                        PairTarget(train_state[chosen[a]], train_state[chosen[b]],
                                                   config.vq_pair_progress, config.vq_pair_hand)});
              }
            }
          }
          for (size_t i : chosen) {
            batch.push_back(&train[i]);
            reference.push_back(&train[train_reference[i]]);
          }
          const VqLosses losses = model->TrainStep(batch, reference, config.vq_moving_weight,
                                                   latent_pairs, config.vq_pair_weight);
          pair_losses.push_back(losses.pair);
          if ((step + 1) % config.log_every == 0) {
            log << "[encoder] step " << step + 1 << " pair term "
                << MeanOfLast(pair_losses, static_cast<size_t>(config.log_every)) << "\n";
          }
          return losses.reconstruction;
        },
        [&](const fs::path& model_file, const fs::path& optimizer_file) {
          model->Save(model_file.string());
          model->SaveOptimizer(optimizer_file.string());
        });
    if (!finished) return nullptr;
    // Reconstruction PSNR of the held-out frames.
    double psnr_sum = 0;
    for (size_t i = 0; i < heldout.size(); i += 48) {
      std::vector<const RgbImage*> batch;
      for (size_t j = i; j < std::min(heldout.size(), i + 48); ++j) batch.push_back(&heldout[j]);
      const auto back = model->Decode(model->Encode(batch));
      for (size_t j = 0; j < batch.size(); ++j) psnr_sum += Psnr(back[j], *batch[j]);
    }
    const double psnr = psnr_sum / heldout.size();
    WriteLossPlot((dir / "loss.png").string(), "image autoencoder: reconstruction MSE",
                  state.losses);
    log << "[encoder] held-out reconstruction PSNR " << psnr << " dB\n";
    nlohmann::json pair_summary = nullptr;
    if (pairs && !pair_losses.empty()) {
      // This run's steps only (a resumed stage does not keep the earlier ones).
      const double recent = MeanOfLast(pair_losses, 100);
      pair_summary = {{"first", pair_losses.front()}, {"last_100_mean", recent}};
      log << "[encoder] pair term: " << pair_losses.front() << " at the first step of this run, "
          << recent << " over its last " << std::min<size_t>(pair_losses.size(), 100) << "\n";
    }
    MarkDone("encoder", {{"heldout_psnr_db", psnr},
                         {"pair_loss", pair_summary},
                         {"heldout_images", heldout.size()},
                         {"train_images", train.size()},
                         {"steps", state.step},
                         {"final_loss", state.losses.back()},
                         {"parameters", model->parameter_count()},
                         {"wall_s", state.wall_s}});
    return model;
  }

  // Stage 3: the text encoder, on the training paraphrases; the held-out ones measure it.
  std::shared_ptr<LearnedTextEncoder> Text(const std::map<std::string, TaskParaphrases>& para) {
    const fs::path dir = work / "text";
    fs::create_directories(dir);
    std::vector<std::string> corpus, texts;
    std::vector<int> labels;
    for (size_t k = 0; k < classes.size(); ++k) {
      for (const std::string& s : para.at(classes[k]).train) {
        corpus.push_back(s);
        texts.push_back(s);
        labels.push_back(static_cast<int>(k));
      }
    }
    TextEncoderConfig tc = config.text;
    tc.classes = static_cast<int>(classes.size());
    WordTokenizer tokenizer = WordTokenizer::Build(corpus);
    if (Done("text")) {
      // The vocabulary the encoder was trained with, not one rebuilt from today's file.
      return std::make_shared<LearnedTextEncoder>(
          LearnedTextEncoder::Load((dir / "model.pt").string(),
                                   WordTokenizer::FromJson(ReadJson(dir / "vocabulary.json")), tc));
    }
    // Short enough to rerun from the start when interrupted.
    const auto start = Clock::now();
    auto model = std::make_shared<LearnedTextEncoder>(tokenizer, tc, config.seed);
    std::vector<double> losses;
    for (int step = 0; step < config.text_steps; ++step) {
      losses.push_back(model->TrainStep(texts, labels, StepSeed(config.seed, 3, step)));
    }
    int correct = 0, total = 0, train_correct = 0;
    for (size_t k = 0; k < classes.size(); ++k) {
      for (const std::string& s : para.at(classes[k]).heldout) {
        correct += model->Classify(s) == static_cast<int>(k);
        ++total;
      }
    }
    for (size_t i = 0; i < texts.size(); ++i)
      train_correct += model->Classify(texts[i]) == labels[i];
    model->Save((dir / "model.pt").string());
    WriteJson(dir / "vocabulary.json", tokenizer.ToJson());
    WriteLossPlot((dir / "loss.png").string(), "text encoder: task cross-entropy", losses);
    const double accuracy = total ? static_cast<double>(correct) / total : 0.0;
    log << "[text] " << config.text_steps << " steps, loss " << losses.back()
        << ", held-out paraphrases classified " << correct << "/" << total << "\n";
    MarkDone("text", {{"steps", config.text_steps},
                      {"final_loss", losses.back()},
                      {"train_accuracy", static_cast<double>(train_correct) / texts.size()},
                      {"heldout_accuracy", accuracy},
                      {"heldout_paraphrases", total},
                      {"vocabulary", tokenizer.size()},
                      {"wall_s", Seconds(start)}});
    return model;
  }

  // The standardised key-frame latents of every episode: clips[e] = H frames of V·latent_dim.
  struct Clips {
    std::vector<std::vector<float>> frames;  // per episode, H × frame_size
    std::vector<float> mean, std;            // per latent channel, of the raw latents
  };
  Clips EncodeClips(const VqAutoencoder& vq, const std::vector<ExpertEpisode>& episodes) {
    Clips c;
    const int d = vq.config().latent_channels;
    std::vector<double> sum(d, 0.0), sq(d, 0.0);
    size_t count = 0;
    for (const ExpertEpisode& e : episodes) {
      const auto key = LoadKeyFrames(e, config.views, config.horizon);
      std::vector<const RgbImage*> images;
      for (const auto& frame : key)
        for (const RgbImage& im : frame) images.push_back(&im);
      std::vector<float> clip;
      for (const Eigen::VectorXf& z : vq.Encode(images)) {
        for (int i = 0; i < z.size(); ++i) {
          sum[i % d] += z[i];
          sq[i % d] += static_cast<double>(z[i]) * z[i];
        }
        count += static_cast<size_t>(z.size() / d);
        clip.insert(clip.end(), z.data(), z.data() + z.size());
      }
      c.frames.push_back(std::move(clip));
    }
    for (int k = 0; k < d; ++k) {
      const double mean = sum[k] / count;
      c.mean.push_back(static_cast<float>(mean));
      c.std.push_back(static_cast<float>(std::sqrt(std::max(sq[k] / count - mean * mean, 1e-8))));
    }
    for (auto& clip : c.frames) {
      for (size_t i = 0; i < clip.size(); ++i) clip[i] = (clip[i] - c.mean[i % d]) / c.std[i % d];
    }
    return c;
  }

  // Stage 4: the video diffusion model on the clips, conditioned on the frozen text encoder.
  std::shared_ptr<VideoDiffusion> Diffusion(const Clips& clips,
                                            const std::vector<ExpertEpisode>& episodes,
                                            const LearnedTextEncoder& text,
                                            const std::map<std::string, TaskParaphrases>& para) {
    const fs::path dir = work / "diffusion";
    fs::create_directories(dir);
    if (Done("diffusion"))
      return std::make_shared<VideoDiffusion>(VideoDiffusion::Load((dir / "model.pt").string()));
    VideoUnetConfig u = config.unet;
    u.views = static_cast<int>(config.views.size());
    u.latent_channels = config.vq.latent_channels;
    u.grid = config.vq.grid();
    u.frames = config.horizon - 1;
    u.text_dim = text.dim();
    std::map<std::string, std::vector<std::vector<float>>> embeddings;
    for (const std::string& task : tasks) {
      for (const std::string& s : para.at(skill.at(task)).train) {
        embeddings[task].push_back(text.Embed(s));
      }
    }
    StageState state;
    std::shared_ptr<VideoDiffusion> model;
    if (fs::exists(dir / "state.json")) {
      state = StageState::FromJson(ReadJson(dir / "state.json"));
      model = std::make_shared<VideoDiffusion>(VideoDiffusion::Load((dir / "model.pt").string()));
      model->LoadOptimizer((dir / "optimizer.pt").string());
      log << "[diffusion] resuming at step " << state.step << "\n";
    } else {
      model = std::make_shared<VideoDiffusion>(u, config.diffusion, config.seed);
      log << "[diffusion] " << model->parameter_count() << " parameters, " << clips.frames.size()
          << " training videos\n";
    }
    const size_t frame = static_cast<size_t>(u.frame_size());
    const bool finished = TrainStage(
        "diffusion", "loss", config.diffusion_steps, &state,
        [&](int step) {
          auto rng = StepRng(config.seed, 4, static_cast<uint64_t>(step));
          std::uniform_int_distribution<size_t> pick(0, clips.frames.size() - 1);
          VideoBatch batch;
          batch.batch = config.diffusion_batch;
          for (int b = 0; b < batch.batch; ++b) {
            const size_t e = pick(rng);
            const std::vector<float>& clip = clips.frames[e];
            batch.first.insert(batch.first.end(), clip.begin(), clip.begin() + frame);
            batch.target.insert(batch.target.end(), clip.begin() + frame, clip.end());
            const auto& options = embeddings.at(episodes[e].task);
            const auto& chosen =
                options[std::uniform_int_distribution<size_t>(0, options.size() - 1)(rng)];
            batch.text.insert(batch.text.end(), chosen.begin(), chosen.end());
          }
          const double decay =
              config.ema_warmup ? std::min(config.diffusion.ema_decay, (1.0 + step) / (10.0 + step))
                                : config.diffusion.ema_decay;
          return model->TrainStep(batch, rng(), decay);
        },
        [&](const fs::path& model_file, const fs::path& optimizer_file) {
          model->Save(model_file.string());
          model->SaveOptimizer(optimizer_file.string());
        });
    if (!finished) return nullptr;
    WriteLossPlot((dir / "loss.png").string(), "video diffusion: v-prediction MSE", state.losses);
    double tail = 0;
    const size_t n = std::min<size_t>(state.losses.size(), 100);
    for (size_t i = state.losses.size() - n; i < state.losses.size(); ++i) tail += state.losses[i];
    MarkDone("diffusion", {{"steps", state.step},
                           {"first_loss", state.losses.front()},
                           {"final_loss_mean100", tail / n},
                           {"parameters", model->parameter_count()},
                           {"videos", clips.frames.size()},
                           {"wall_s", state.wall_s}});
    return model;
  }

  bool Run() {
    const auto pipeline_start = Clock::now();
    Dataset();
    // The recipe's tasks, or every task of the dataset in its own order.
    tasks =
        config.tasks.empty() || IsTaskGroup(config.tasks) ? DatasetTasks(DataDir()) : config.tasks;
    const auto episodes = ListExpertDataset(DataDir(), tasks);
    log << "[data] " << episodes.size() << " episodes from " << DataDir() << "\n";
    const auto para = LoadParaphrases(config.paraphrases);
    for (const std::string& task : tasks) {
      const auto e = std::find_if(episodes.begin(), episodes.end(),
                                  [&](const ExpertEpisode& x) { return x.task == task; });
      try {
        skill[task] = ParaphraseKey(para, task, e == episodes.end() ? "" : e->text);
      } catch (const InvalidArgument& error) {
        TEVIR_THROW_UNLESS(false, config.paraphrases, ": ", error.what());
      }
      if (std::find(classes.begin(), classes.end(), skill[task]) == classes.end()) {
        classes.push_back(skill[task]);
      }
    }
    auto vq = Encoder(episodes);
    if (!vq) return false;
    auto text = Text(para);
    const Clips clips = EncodeClips(*vq, episodes);
    auto video = Diffusion(clips, episodes, *text, para);
    if (!video) return false;

    // Stage 5: the bundle, staged in the work folder, with each task's mean expert key frames.
    const fs::path staged = work / "bundle" / "staged";
    if (!Done("bundle")) {
      std::map<std::string, std::vector<MultiViewLatent>> mean_expert;
      std::map<std::string, int> counts;
      const size_t per_view = static_cast<size_t>(vq->config().latent_dim());
      for (size_t e = 0; e < episodes.size(); ++e) {
        auto& frames = mean_expert[episodes[e].task];
        if (frames.empty()) {
          frames.assign(config.horizon,
                        MultiViewLatent(config.views.size(), Eigen::VectorXf::Zero(per_view)));
        }
        for (int h = 0; h < config.horizon; ++h) {
          for (size_t v = 0; v < config.views.size(); ++v) {
            const float* p = clips.frames[e].data() + (h * config.views.size() + v) * per_view;
            frames[h][v] += Eigen::Map<const Eigen::VectorXf>(p, per_view);
          }
        }
        ++counts[episodes[e].task];
      }
      for (auto& [task, frames] : mean_expert) {
        for (auto& frame : frames)
          for (auto& v : frame) v /= static_cast<float>(counts[task]);
      }
      nlohmann::json manifest;
      manifest["name"] = config.name;
      manifest["sampler"] = {{"ddim_steps", config.sampler.ddim_steps},
                             {"guidance", config.sampler.guidance}};
      // Per-task defaults. θ starts at c, the task's mean cosine of consecutive real key
      // frames: an observation unlocks the next plan frame once it is as close to it as two
      // neighbouring expert key frames are to each other (docs/model.md). tevir-server does
      // not read these yet; issue 5 calibrates θ against generated plans.
      std::map<std::string, double> consecutive;
      for (size_t e = 0; e < episodes.size(); ++e) {
        double sum = 0;
        for (int h = 1; h < config.horizon; ++h) {
          for (size_t v = 0; v < config.views.size(); ++v) {
            const auto at = [&](int k) {
              return Eigen::Map<const Eigen::VectorXf>(
                  clips.frames[e].data() + (k * config.views.size() + v) * per_view, per_view);
            };
            const double n = at(h).norm() * at(h - 1).norm();
            sum += n > 0 ? at(h).dot(at(h - 1)) / n : 0.0;
          }
        }
        consecutive[episodes[e].task] += sum / ((config.horizon - 1) * config.views.size());
      }
      for (const std::string& task : tasks) {
        const double c = consecutive[task] / counts[task];
        nlohmann::json weights;
        for (const std::string& v : config.views) weights[v] = 1.0;
        manifest["tasks"][task] = {{"text", para.at(skill.at(task)).train.front()},
                                   {"training_episodes", counts[task]},
                                   {"consecutive_key_frame_cosine", c},
                                   {"theta", c},
                                   {"weights", weights}};
      }
      std::vector<uint64_t> seeds;
      for (const auto& e : episodes) seeds.push_back(e.seed);
      std::sort(seeds.begin(), seeds.end());
      seeds.erase(std::unique(seeds.begin(), seeds.end()), seeds.end());
      manifest["training"] = {{"recipe", config.Recipe()},
                              {"data",
                               {{"dir", DataDir()},
                                {"episodes", episodes.size()},
                                {"seeds", seeds},
                                {"source", "`tevir-sim collect` (scripted experts)"}}},
                              {"dataset", fs::exists(work / "dataset" / "done.json")
                                              ? ReadJson(work / "dataset" / "done.json")
                                              : nlohmann::json{{"given", DataDir()}}},
                              {"encoder", ReadJson(work / "encoder" / "done.json")},
                              {"text", ReadJson(work / "text" / "done.json")},
                              {"diffusion", ReadJson(work / "diffusion" / "done.json")}};
      const ModelBundle bundle(manifest, config.views, vq, clips.mean, clips.std, text, classes,
                               video, mean_expert);
      bundle.Save(staged.string());
      MarkDone("bundle", {{"dir", staged.string()}});
      log << "[bundle] staged in " << staged.string() << "\n";
    }

    // Stage 6: evaluation on held-out seeds and paraphrases.
    if (!Done("eval")) {
      const auto eval_start = Clock::now();
      EvalOptions e;
      e.bundle_dir = staged.string();
      e.out_dir = (work / "eval").string();
      e.paraphrases = config.paraphrases;
      e.tasks = tasks;
      e.episodes = config.eval_episodes;
      e.first_seed = config.eval_first_seed;
      const auto metrics = EvaluateBundle(e, log);
      MarkDone("eval", {{"overall", metrics["overall"]}, {"wall_s", Seconds(eval_start)}});
    }

    // Stage 7: the finished bundle and its model card.
    fs::create_directories(config.out_dir);
    for (const auto& entry : fs::directory_iterator(staged)) {
      fs::copy_file(entry.path(), fs::path(config.out_dir) / entry.path().filename(),
                    fs::copy_options::overwrite_existing);
    }
    const fs::path card = fs::path(config.out_dir) / "card";
    fs::create_directories(card);
    for (const char* stage : {"encoder", "text", "diffusion"}) {
      fs::copy_file(work / stage / "loss.png", card / (std::string(stage) + "-loss.png"),
                    fs::copy_options::overwrite_existing);
    }
    for (const auto& entry : fs::directory_iterator(work / "eval")) {
      if (entry.path().extension() == ".png" || entry.path().filename() == "metrics.json") {
        fs::copy_file(entry.path(), card / entry.path().filename(),
                      fs::copy_options::overwrite_existing);
      }
    }
    WriteModelCard(
        config.out_dir, ReadJson(fs::path(config.out_dir) / "manifest.json"),
        ReadJson(work / "eval" / "metrics.json"),
        ReadJson(work / "eval" / "done.json").value("wall_s", 0.0),
        (config.preset == "tiny" ? "--tiny" : "--recipe " + config.preset) + config.preset_flags);
    log << "[done] bundle in " << config.out_dir << " (this call: " << Eta(Seconds(pipeline_start))
        << ")\n";
    return true;
  }
};

// FNV-1a of a file's bytes, as hex ("missing" if it cannot be read): the recipe records the
// paraphrases the text encoder learned from.
std::string FileDigest(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return "missing";
  uint64_t h = 1469598103934665603ull;
  char c;
  while (in.get(c)) {
    h ^= static_cast<unsigned char>(c);
    h *= 1099511628211ull;
  }
  char hex[17];
  std::snprintf(hex, sizeof(hex), "%016llx", static_cast<unsigned long long>(h));
  return hex;
}

}  // namespace

TrainConfig TrainConfig::V1() {
  TrainConfig c;
  c.vq.channels = 32;
  c.vq.latent_channels = 8;
  c.vq.codebook_size = 256;
  c.unet.base_channels = 48;
  c.sampler.ddim_steps = 20;
  return c;
}

TrainConfig TrainConfig::V2() {
  TrainConfig c = V1();
  c.preset = "v2";
  c.tasks = {"all"};
  c.vq_moving_weight = 10.0;
  c.ema_warmup = true;
  c.diffusion_steps = 5000;
  return c;
}

TrainConfig TrainConfig::V3() {
  TrainConfig c = V2();
  c.preset = "v3";
  c.vq_pair_weight = 1.0;
  c.collect_wander = 60;
  return c;
}

TrainConfig TrainConfig::Default() { return V2(); }

TrainConfig TrainConfig::Named(const std::string& name) {
  if (name == "v1") return V1();
  if (name == "v2") return V2();
  if (name == "v3") return V3();
  if (name == "default") return Default();
  TEVIR_THROW_UNLESS(false, "unknown recipe '", name, "' (v1, v2, v3 or default)");
  return {};
}

TrainConfig TrainConfig::Tiny() {
  TrainConfig c;
  c.name = "tiny";
  c.preset = "tiny";
  c.tasks = {"drawer-open", "button-press"};
  c.episodes = 2;
  c.vq.channels = 8;
  c.vq.latent_channels = 4;
  c.vq.codebook_size = 16;
  c.vq_steps = 20;
  c.vq_batch = 8;
  c.vq_stride = 4;
  c.text.word_dim = 8;
  c.text.hidden = 16;
  c.text.dim = 8;
  c.text_steps = 20;
  c.unet.base_channels = 8;
  c.unet.heads = 2;
  c.diffusion.train_timesteps = 100;
  c.diffusion.learning_rate = 1e-3;
  c.diffusion.ema_decay = 0.5;
  c.diffusion_steps = 30;
  c.diffusion_batch = 4;
  c.sampler.ddim_steps = 4;
  c.checkpoint_every = 10;
  c.log_every = 10;
  c.eval_episodes = 1;
  return c;
}

nlohmann::json TrainConfig::Recipe() const {
  nlohmann::json r = {
      {"name", name},
      {"tasks", tasks},
      {"paraphrases_fnv1a64", FileDigest(paraphrases)},
      {"image_size", vq.image_size},
      {"episodes", episodes},
      {"first_seed", first_seed},
      {"data_dir", data_dir},
      {"views", views},
      {"horizon", horizon},
      {"seed", seed},
      {"encoder",
       {{"channels", vq.channels},
        {"latent_channels", vq.latent_channels},
        {"codebook_size", vq.codebook_size},
        {"downsamples", vq.downsamples},
        {"commitment", vq.commitment},
        {"learning_rate", vq.learning_rate},
        {"steps", vq_steps},
        {"batch", vq_batch},
        {"stride", vq_stride},
        {"moving_weight", vq_moving_weight}}},
      {"text",
       {{"max_tokens", text.max_tokens},
        {"word_dim", text.word_dim},
        {"hidden", text.hidden},
        {"dim", text.dim},
        {"word_dropout", text.word_dropout},
        {"learning_rate", text.learning_rate},
        {"steps", text_steps}}},
      {"diffusion",
       {{"base_channels", unet.base_channels},
        {"heads", unet.heads},
        {"train_timesteps", diffusion.train_timesteps},
        {"cond_dropout", diffusion.cond_dropout},
        {"learning_rate", diffusion.learning_rate},
        {"ema_decay", diffusion.ema_decay},
        {"ema_warmup", ema_warmup},
        {"steps", diffusion_steps},
        {"batch", diffusion_batch}}},
      {"sampler", {{"ddim_steps", sampler.ddim_steps}, {"guidance", sampler.guidance}}},
      {"eval", {{"episodes", eval_episodes}, {"first_seed", eval_first_seed}}}};
  // Written only when on, so the recipes of v1 and v2 (and their work folders) stay as they were.
  if (collect_wander > 0) r["wander"] = collect_wander;
  if (collect_undone > 0)
    r["undone"] = {{"frames", collect_undone}, {"spread", collect_undone_spread}};
  if (vq_pair_weight > 0) {
    r["encoder"]["pair"] = {{"weight", vq_pair_weight},
                            {"progress", vq_pair_progress},
                            {"hand", vq_pair_hand},
                            {"groups", vq_pair_groups}};
  }
  return r;
}

void TrainConfig::Validate() const {
  TEVIR_THROW_UNLESS(!work_dir.empty(), "a work folder (--work) is needed");
  TEVIR_THROW_UNLESS(!out_dir.empty(), "an output bundle folder (--out) is needed");
  TEVIR_THROW_UNLESS(horizon >= 2, "horizon must be >= 2");
  TEVIR_THROW_UNLESS(episodes >= 1 && eval_episodes >= 1, "episodes must be >= 1");
  TEVIR_THROW_UNLESS(vq_steps >= 1 && text_steps >= 1 && diffusion_steps >= 1,
                     "every stage needs at least one step");
  TEVIR_THROW_UNLESS(vq_batch >= 1 && diffusion_batch >= 1 && vq_stride >= 1,
                     "batches and stride must be >= 1");
  TEVIR_THROW_UNLESS(checkpoint_every >= 1 && log_every >= 1,
                     "checkpoint_every and log_every must be >= 1");
  TEVIR_THROW_UNLESS(collect_wander >= 0, "collect_wander must be >= 0");
  TEVIR_THROW_UNLESS(collect_undone >= 0, "collect_undone must be >= 0");
  TEVIR_THROW_UNLESS(std::isfinite(collect_undone_spread) && collect_undone_spread > 0,
                     "collect_undone_spread must be > 0");
  TEVIR_THROW_UNLESS(std::isfinite(vq_pair_weight) && vq_pair_weight >= 0 &&
                         std::isfinite(vq_pair_progress) && vq_pair_progress >= 0 &&
                         std::isfinite(vq_pair_hand) && vq_pair_hand >= 0,
                     "the encoder's pair weight, progress and hand scales must be finite and >= 0");
  TEVIR_THROW_UNLESS(
      vq_pair_weight == 0 ||
          (vq_pair_groups >= 1 && vq_batch % vq_pair_groups == 0 && vq_batch / vq_pair_groups >= 2),
      "with the pair term on, vq_batch (", vq_batch, ") must be a multiple of ", "vq_pair_groups (",
      vq_pair_groups, ") with at least 2 frames a group");
  for (const std::string& task : tasks) {
    TEVIR_THROW_UNLESS(!task.empty(), "a task name is empty");
  }
  vq.Validate();
  text.Validate();
  diffusion.Validate();
  TEVIR_THROW_UNLESS(unet.base_channels >= 4 && unet.base_channels % 2 == 0 && unet.heads >= 1 &&
                         (2 * unet.base_channels) % unet.heads == 0,
                     "unet: base_channels must be even and >= 4, heads must divide 2·base");
  TEVIR_THROW_UNLESS(sampler.ddim_steps >= 1 && sampler.ddim_steps <= diffusion.train_timesteps,
                     "sampler.ddim_steps must be in [1, train_timesteps]");
  TEVIR_THROW_UNLESS(std::isfinite(sampler.guidance) && sampler.guidance >= 0,
                     "sampler.guidance must be finite and >= 0");
}

bool RunPipeline(const TrainConfig& config, std::ostream& log) {
  config.Validate();
  Pipeline p{config, log, {}, {}, {}, fs::path(config.work_dir)};
  fs::create_directories(p.work);
  // A work folder belongs to one recipe: resuming with another would mix two models.
  const fs::path recipe = p.work / "recipe.json";
  if (fs::exists(recipe)) {
    TEVIR_THROW_UNLESS(ReadJson(recipe) == config.Recipe(), "work folder '", config.work_dir,
                       "' was started with another recipe (", recipe.string(),
                       "); use a fresh --work folder or the same options");
  } else {
    WriteJson(recipe, config.Recipe());
  }
  return p.Run();
}

}  // namespace tevir

namespace tevir {

nlohmann::json DistillConfig::Recipe() const {
  return {{"teacher_encoder_fnv1a64", FileDigest((fs::path(bundle_dir) / "encoder.pt").string())},
          {"data_dir", data_dir},
          {"tasks", tasks},
          {"episodes", episodes},
          {"first_seed", first_seed},
          {"views", views},
          {"channels", channels},
          {"steps", steps},
          {"batch", batch},
          {"stride", stride},
          {"learning_rate", learning_rate},
          {"seed", seed}};
}

void DistillConfig::Validate() const {
  TEVIR_THROW_UNLESS(!bundle_dir.empty(), "a bundle (--bundle) is needed");
  TEVIR_THROW_UNLESS(!work_dir.empty(), "a work folder (--work) is needed");
  TEVIR_THROW_UNLESS(episodes >= 2,
                     "distill needs at least 2 episodes per task (the last of "
                     "each task is held out), got ",
                     episodes);
  TEVIR_THROW_UNLESS(channels >= 1 && steps >= 1 && batch >= 1 && stride >= 1,
                     "channels, steps, batch and stride must be >= 1");
  TEVIR_THROW_UNLESS(std::isfinite(learning_rate) && learning_rate > 0,
                     "learning_rate must be > 0");
  TEVIR_THROW_UNLESS(checkpoint_every >= 1 && log_every >= 1,
                     "checkpoint_every and log_every must be >= 1");
  TEVIR_THROW_UNLESS(!views.empty(), "no views");
}

namespace {

// The held-out agreement of a fast encoder with its teacher, in the bundle's latent space:
// the share of grid cells given the same codebook vector, and the cosine of each image's
// standardised latents (what the reward compares), mean and 1st percentile.
nlohmann::json Agreement(const ModelBundle& bundle, const FastEncoder& fast,
                         const std::vector<RgbImage>& images) {
  const VqAutoencoder& teacher = bundle.autoencoder();
  const int d = teacher.config().latent_channels;
  int64_t cells = 0, same = 0;
  std::vector<double> cosines;
  for (size_t i = 0; i < images.size(); i += 24) {
    std::vector<const RgbImage*> batch;
    for (size_t j = i; j < std::min(images.size(), i + 24); ++j) batch.push_back(&images[j]);
    const auto a = teacher.Encode(batch);
    const auto b = fast.Encode(batch, teacher);
    for (size_t k = 0; k < a.size(); ++k) {
      double ab = 0, aa = 0, bb = 0;
      for (int c = 0; c < a[k].size(); c += d) {
        ++cells;
        same += a[k].segment(c, d) == b[k].segment(c, d) ? 1 : 0;
      }
      Eigen::VectorXf sa = a[k], sb = b[k];
      bundle.Standardise(sa);
      bundle.Standardise(sb);
      for (int c = 0; c < sa.size(); ++c) {
        const double x = sa[c], y = sb[c];
        ab += x * y;
        aa += x * x;
        bb += y * y;
      }
      cosines.push_back(aa > 0 && bb > 0 ? ab / std::sqrt(aa * bb) : 0.0);
    }
  }
  std::sort(cosines.begin(), cosines.end());
  double sum = 0;
  for (double c : cosines) sum += c;
  return {{"images", images.size()},
          {"code_agreement", cells > 0 ? static_cast<double>(same) / cells : 0.0},
          {"latent_cosine_mean", cosines.empty() ? 0.0 : sum / cosines.size()},
          {"latent_cosine_p01", cosines.empty() ? 0.0 : cosines[cosines.size() / 100]}};
}

}  // namespace

bool RunDistill(const DistillConfig& d, std::ostream& log) {
  d.Validate();
  const auto bundle = ModelBundle::Load(d.bundle_dir);
  TEVIR_THROW_UNLESS(bundle->views() == d.views, "bundle '", d.bundle_dir,
                     "' has other views than the distillation's");
  // The pipeline's machinery (the dataset stage, the training loop) with these settings.
  TrainConfig tc;
  tc.work_dir = d.work_dir;
  tc.out_dir = d.bundle_dir;
  tc.data_dir = d.data_dir;
  tc.tasks = d.tasks;
  tc.episodes = d.episodes;
  tc.first_seed = d.first_seed;
  tc.views = d.views;
  tc.vq = bundle->autoencoder().config();
  tc.checkpoint_every = d.checkpoint_every;
  tc.log_every = d.log_every;
  tc.stop_after_steps = d.stop_after_steps;
  Pipeline p{tc, log, {}, {}, {}, fs::path(d.work_dir)};
  fs::create_directories(p.work);
  const fs::path recipe = p.work / "recipe.json";
  if (fs::exists(recipe)) {
    TEVIR_THROW_UNLESS(ReadJson(recipe) == d.Recipe(), "work folder '", d.work_dir,
                       "' was started with another distillation (", recipe.string(),
                       "); use a fresh --work folder or the same options and bundle");
  } else {
    WriteJson(recipe, d.Recipe());
  }
  p.Dataset();
  const std::vector<std::string> tasks =
      d.tasks.empty() || IsTaskGroup(d.tasks) ? DatasetTasks(p.DataDir()) : d.tasks;
  const auto episodes = ListExpertDataset(p.DataDir(), tasks);
  // Every episode but the last of each task trains; the last ones measure the agreement.
  std::vector<RgbImage> train, heldout;
  for (size_t i = 0; i < episodes.size(); ++i) {
    const bool last_of_task = i + 1 == episodes.size() || episodes[i + 1].task != episodes[i].task;
    auto frames = LoadFrames(episodes[i], d.views, last_of_task ? 2 : d.stride);
    auto& into = last_of_task ? heldout : train;
    std::move(frames.begin(), frames.end(), std::back_inserter(into));
  }
  TEVIR_THROW_UNLESS(!train.empty() && !heldout.empty(), "the dataset '", p.DataDir(),
                     "' gives no training or no held-out frames");
  const VqAutoencoder& teacher = bundle->autoencoder();
  const FastEncoderConfig fc = [&] {
    FastEncoderConfig c = FastEncoderConfig::For(teacher.config(), d.channels);
    c.learning_rate = d.learning_rate;
    return c;
  }();
  log << "[fast-encoder] " << train.size() << " training images, " << heldout.size()
      << " held-out images; " << fc.Flops() * 1e-6 << " MFLOP an image against the teacher's "
      << teacher.config().EncoderFlops() * 1e-6 << "\n";
  const fs::path dir = p.work / "fast-encoder";
  fs::create_directories(dir);
  StageState state;
  std::unique_ptr<FastEncoder> model;
  if (fs::exists(dir / "state.json")) {
    state = StageState::FromJson(ReadJson(dir / "state.json"));
    model = std::make_unique<FastEncoder>(FastEncoder::Load((dir / "model.pt").string()));
    model->LoadOptimizer((dir / "optimizer.pt").string());
    log << "[fast-encoder] resuming at step " << state.step << "\n";
  } else {
    model = std::make_unique<FastEncoder>(fc, d.seed);
    log << "[fast-encoder] " << model->parameter_count() << " parameters\n";
  }
  const bool finished = p.TrainStage(
      "fast-encoder", "z_e MSE", d.steps, &state,
      [&](int step) {
        auto rng = StepRng(d.seed, 8, static_cast<uint64_t>(step));
        std::uniform_int_distribution<size_t> pick(0, train.size() - 1);
        std::vector<const RgbImage*> batch;
        for (int b = 0; b < d.batch; ++b) batch.push_back(&train[pick(rng)]);
        return model->DistillStep(batch, teacher);
      },
      [&](const fs::path& model_file, const fs::path& optimizer_file) {
        model->Save(model_file.string());
        model->SaveOptimizer(optimizer_file.string());
      });
  if (!finished) return false;
  WriteLossPlot((dir / "loss.png").string(), "fast encoder: z_e MSE against the teacher",
                state.losses);
  const nlohmann::json agreement = Agreement(*bundle, *model, heldout);
  log << "[fast-encoder] held-out: code agreement " << agreement["code_agreement"].get<double>()
      << ", latent cosine mean " << agreement["latent_cosine_mean"].get<double>() << " (1st "
      << "percentile " << agreement["latent_cosine_p01"].get<double>() << ")\n";

  // Into the bundle: the weights through a rename, then the manifest's section.
  const fs::path weights = fs::path(d.bundle_dir) / "fast_encoder.pt";
  model->Save(weights.string() + ".tmp");
  fs::rename(weights.string() + ".tmp", weights);
  nlohmann::json manifest = ReadJson(fs::path(d.bundle_dir) / "manifest.json");
  manifest["fast_encoder"] = {{"file", "fast_encoder.pt"},
                              {"channels", fc.channels},
                              {"downsamples", fc.downsamples},
                              {"parameters", model->parameter_count()},
                              {"mflop_per_image", fc.Flops() * 1e-6},
                              {"teacher_mflop_per_image", teacher.config().EncoderFlops() * 1e-6},
                              {"distill", d.Recipe()},
                              {"final_loss", state.losses.back()},
                              {"wall_s", state.wall_s},
                              {"heldout", agreement}};
  manifest["fast_encoder"]["distill"].erase("data_dir");
  WriteJson(fs::path(d.bundle_dir) / "manifest.json", manifest);
  const auto check = ModelBundle::Load(d.bundle_dir);  // the bundle still loads, with it
  TEVIR_THROW_UNLESS(check->has_fast_encoder(), "the bundle did not take the fast encoder");
  const fs::path card = fs::path(d.bundle_dir) / "card";
  if (fs::is_directory(card))
    fs::copy_file(dir / "loss.png", card / "fast-encoder-loss.png",
                  fs::copy_options::overwrite_existing);
  // The model card's section (replacing an earlier distillation's).
  const fs::path readme = fs::path(d.bundle_dir) / "README.md";
  if (fs::exists(readme)) {
    std::ifstream in(readme);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    in.close();
    const std::string heading = "\n## Fast encoder (tevir-train distill)\n";
    if (const size_t at = text.find(heading); at != std::string::npos) text.erase(at);
    // A stream, not a fixed buffer: the paragraph is near 500 characters and grows with the
    // figures.
    std::ostringstream section;
    section << std::fixed << heading
            << "\nA fast image encoder distilled from `encoder.pt` (`fast_encoder.pt`, "
            << model->parameter_count() << " parameters, " << std::setprecision(1)
            << fc.Flops() * 1e-6 << " MFLOP an image against "
            << teacher.config().EncoderFlops() * 1e-6 << "): " << d.steps << " steps of batch "
            << d.batch << " on " << train.size() << " frames, " << std::setprecision(0)
            << state.wall_s << " s. On the " << heldout.size()
            << " held-out frames it picks the teacher's codebook vector in " << std::setprecision(1)
            << 100.0 * agreement["code_agreement"].get<double>()
            << "% of the grid cells; the cosine of its standardised latents to the teacher's is "
            << std::setprecision(4) << agreement["latent_cosine_mean"].get<double>()
            << " on average (1st percentile " << agreement["latent_cosine_p01"].get<double>()
            << "). The server uses it with `encoder: {kind: vq, fast: true}` (docs/model.md, "
               "\"Fast encoder\").\n";
    std::ofstream(readme) << text << section.str();
  }
  p.MarkDone("fast-encoder", manifest["fast_encoder"]);
  log << "[fast-encoder] written into " << d.bundle_dir << " (" << state.wall_s << " s of "
      << "training)\n";
  return true;
}

}  // namespace tevir
