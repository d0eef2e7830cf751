#include "reward_server/model/train/evaluation.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>

#include "base/check.h"
#include "reward_server/core/episode_metrics.h"
#include "reward_server/core/episode_reward.h"
#include "reward_server/core/projection.h"
#include "reward_server/core/similarity.h"
#include "reward_server/model/bundle.h"
#include "reward_server/model/paraphrases.h"
#include "reward_server/model/train/expert_dataset.h"

namespace tevir {
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::steady_clock;

double Ms(Clock::time_point since) {
  return std::chrono::duration<double, std::milli>(Clock::now() - since).count();
}

// Mean over views of the cosine of two frames' latents.
double FrameCosine(const MultiViewLatent& a, const MultiViewLatent& b) {
  return ViewSimilarity(a, b, std::vector<double>(a.size(), 1.0));
}

}  // namespace

double Psnr(const RgbImage& a, const RgbImage& b) {
  TEVIR_THROW_UNLESS(a.pixels.size() == b.pixels.size() && !a.pixels.empty(),
                     "PSNR needs two images of one size");
  double se = 0;
  for (size_t p = 0; p < a.pixels.size(); ++p) {
    const double d = (a.pixels[p] - b.pixels[p]) / 255.0;
    se += d * d;
  }
  return 10 * std::log10(1.0 / std::max(se / static_cast<double>(a.pixels.size()), 1e-10));
}

namespace {

double FramePsnr(const std::vector<RgbImage>& a, const std::vector<RgbImage>& b) {
  double sum = 0;
  for (size_t v = 0; v < a.size(); ++v) sum += Psnr(a[v], b[v]);
  return sum / static_cast<double>(a.size());
}

// A column per key frame, the views stacked; a row of real frames above a row of generated.
void WriteContactSheet(const std::string& path, const std::string& title,
                       const std::vector<std::vector<RgbImage>>& real,
                       const std::vector<std::vector<RgbImage>>& generated) {
  const int s = real[0][0].width, views = static_cast<int>(real[0].size());
  const int frames = static_cast<int>(real.size()), label = 70, header = 28, gap = 6;
  cv::Mat sheet(header + 2 * views * s + gap, label + frames * s, CV_8UC3,
                cv::Scalar(255, 255, 255));
  cv::putText(sheet, title, {4, 19}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0}, 1, cv::LINE_AA);
  const auto paste = [&](const RgbImage& im, int x, int y) {
    cv::Mat rgb(im.height, im.width, CV_8UC3, const_cast<uint8_t*>(im.pixels.data()));
    cv::Mat bgr;
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    bgr.copyTo(sheet(cv::Rect(x, y, im.width, im.height)));
  };
  for (int h = 0; h < frames; ++h) {
    for (int v = 0; v < views; ++v) {
      paste(real[h][v], label + h * s, header + v * s);
      paste(generated[h][v], label + h * s, header + views * s + gap + v * s);
    }
  }
  cv::putText(sheet, "real", {4, header + views * s / 2}, cv::FONT_HERSHEY_SIMPLEX, 0.45, {0, 0, 0},
              1, cv::LINE_AA);
  cv::putText(sheet, "model", {4, header + views * s + gap + views * s / 2},
              cv::FONT_HERSHEY_SIMPLEX, 0.45, {0, 0, 0}, 1, cv::LINE_AA);
  TEVIR_THROW_UNLESS(cv::imwrite(path, sheet), "cannot write ", path);
}

struct Sums {
  std::vector<double> model, first, mean;  // per frame index
  double model_psnr = 0, first_psnr = 0, mean_psnr = 0;
  int count = 0;
};

// What the offline reward does inside one task's expert episodes.
struct Inside {
  std::vector<double> errors, ratios;
  std::vector<double> first_to_success, neighbours;  // per view, summed
  int ranged = 0;
  // Each episode's latents up to its success, for the range of centred latents.
  std::vector<std::vector<MultiViewLatent>> episodes;
};

double MeanOf(const std::vector<double>& v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  double s = 0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

nlohmann::json Number(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

std::vector<const RgbImage*> Pointers(const std::vector<RgbImage>& images) {
  std::vector<const RgbImage*> out;
  for (const RgbImage& im : images) out.push_back(&im);
  return out;
}

double MeanFrom1(const std::vector<double>& per_frame) {
  double s = 0;
  for (size_t h = 1; h < per_frame.size(); ++h) s += per_frame[h];
  return s / static_cast<double>(per_frame.size() - 1);
}

}  // namespace

nlohmann::json EvaluateBundle(const EvalOptions& options, std::ostream& log) {
  TEVIR_THROW_UNLESS(!options.out_dir.empty(), "an output folder (--out) is needed");
  TEVIR_THROW_UNLESS(options.episodes >= 1, "episodes must be >= 1");
  const auto bundle = ModelBundle::Load(options.bundle_dir);
  const ModelBundle::Encoder which = bundle->EncoderFor(options.fast_encoder);
  const int horizon = bundle->horizon();
  std::vector<std::string> tasks = options.tasks;
  if (tasks.empty()) tasks = bundle->task_names();
  for (const std::string& task : tasks) {
    TEVIR_THROW_UNLESS(bundle->mean_expert(task) != nullptr, "the bundle was not trained on '",
                       task, "'");
  }
  nlohmann::json calibration;
  if (!options.calibration.empty()) {
    std::ifstream in(options.calibration);
    TEVIR_THROW_UNLESS(in.good(), "cannot read the calibration ", options.calibration);
    try {
      in >> calibration;
    } catch (const nlohmann::json::exception& error) {
      TEVIR_THROW_UNLESS(false, options.calibration, " is not JSON: ", error.what());
    }
    for (const std::string& task : tasks) {
      TEVIR_THROW_UNLESS(calibration.contains("tasks") && calibration["tasks"].contains(task),
                         options.calibration, " has no θ for '", task, "'");
    }
  }
  // A calibration made with --projection compares projected latents; so does the evaluation.
  std::shared_ptr<const LatentProjection> projection;
  if (calibration.contains("projection")) {
    projection = LoadProjection(calibration["projection"].get<std::string>());
  }
  fs::create_directories(options.out_dir);
  const std::string data =
      ExpertDataOrCollect(options.data_dir, options.out_dir, tasks, options.episodes,
                          options.first_seed, bundle->image_size(), "eval", log);
  const auto episodes = ListExpertDataset(data, tasks);
  const auto para = LoadParaphrases(options.paraphrases);
  SampleOptions sampling = bundle->default_sampling();
  TEVIR_THROW_UNLESS(options.ddim_steps >= 0, "ddim_steps must be >= 0 (0: the bundle's)");
  if (options.ddim_steps > 0) sampling.ddim_steps = options.ddim_steps;

  nlohmann::json metrics;
  metrics["bundle"] = options.bundle_dir;
  metrics["episodes_per_task"] = options.episodes;
  metrics["first_seed"] = options.first_seed;
  metrics["heldout_text"] = options.heldout_text;
  metrics["fast_encoder"] = options.fast_encoder;
  metrics["sampler"] = {{"ddim_steps", sampling.ddim_steps},
                        {"guidance", sampling.guidance},
                        {"noise_seed_offset", options.noise_seed_offset}};
  double plan_ms_sum = 0;
  int plans = 0;
  std::map<std::string, Sums> sums;
  std::map<std::string, Inside> inside;
  HandProbeSet probe;
  // The same probe on the plan's decoded pictures encoded again, as tevir-eval measures a
  // served plan (it sees the Plan's images, not its latents).
  HandProbeSet reencoded_probe;
  ObjectProbeSet object_probe;
  uint64_t fit_episodes = 0;
  std::map<std::string, int> index_in_task;
  for (const ExpertEpisode& e : episodes) {
    const int i = index_in_task[e.task]++;
    if (i >= options.episodes) continue;
    const TaskParaphrases& p = para.at(ParaphraseKey(para, e.task, e.text));
    const auto& heldout = p.heldout;
    const std::string text = options.heldout_text && !heldout.empty()
                                 ? heldout[static_cast<size_t>(i) % heldout.size()]
                                 : p.train.front();
    const auto key = LoadKeyFrames(e, bundle->views(), horizon);
    std::vector<MultiViewLatent> real;
    for (const auto& frame : key) {
      std::vector<const RgbImage*> views;
      for (const RgbImage& im : frame) views.push_back(&im);
      real.push_back(bundle->EncodeViews(views, which));
    }
    // The plan, seeded by the episode, and its pictures.
    SampleOptions o = sampling;
    o.seed = e.seed + options.noise_seed_offset;
    const auto start = Clock::now();
    const auto plan = bundle->GeneratePlan(real[0], text, o);
    std::vector<std::vector<RgbImage>> plan_images{key[0]};
    for (int h = 1; h < horizon; ++h) plan_images.push_back(bundle->DecodeViews(plan[h]));
    plan_ms_sum += Ms(start);
    ++plans;
    const auto& mean = *bundle->mean_expert(e.task);
    const auto first_images = bundle->DecodeViews(real[0]);
    Sums& s = sums[e.task];
    s.model.resize(horizon);
    s.first.resize(horizon);
    s.mean.resize(horizon);
    for (int h = 0; h < horizon; ++h) {
      s.model[h] += FrameCosine(plan[h], real[h]);
      s.first[h] += FrameCosine(real[0], real[h]);
      s.mean[h] += h == 0 ? 1.0 : FrameCosine(mean[h], real[h]);
      if (h == 0) continue;
      s.model_psnr += FramePsnr(plan_images[h], key[h]);
      s.first_psnr += FramePsnr(first_images, key[h]);
      s.mean_psnr += FramePsnr(bundle->DecodeViews(mean[h]), key[h]);
    }
    ++s.count;
    // Inside the episode (docs/reward-quality.md): the pointer of the reward on the expert's
    // own frames with the bundle's θ and view weights, the similarity range per view, and the
    // hand probe's samples (every second real frame; the plan's latents against the expert's
    // hand at each key frame step).
    if (e.success_step >= 1) {
      const auto frames = LoadEpisodeFrames(e, bundle->views(), e.steps - 1);
      std::vector<MultiViewLatent> z;
      for (const auto& frame : frames) {
        z.push_back(bundle->EncodeViews(Pointers(frame), which));
      }
      Inside& in = inside[e.task];
      const bool held_out = i % 2 == 1;
      const uint64_t group = held_out ? 0 : fit_episodes++;
      const auto hand = LoadHandTrajectory(e);
      const ViewRange range =
          AddExpertEpisode(z, hand, e.success_step, plan, held_out, group, &probe);
      std::vector<MultiViewLatent> reencoded{real[0]};
      for (int h = 1; h < horizon; ++h) {
        reencoded.push_back(bundle->EncodeViews(Pointers(plan_images[h]), which));
      }
      AddExpertEpisode(z, hand, e.success_step, reencoded, held_out, group, &reencoded_probe);
      const std::vector<double> joint = LoadJointTrajectory(e);
      if (!joint.empty()) {
        AddObjectSamples(z, ObjectProgress(joint, e.success_step), e.success_step, plan, held_out,
                         group, &object_probe);
      }
      in.first_to_success.resize(range.first_to_success.size(), 0.0);
      in.neighbours.resize(range.neighbours.size(), 0.0);
      for (size_t v = 0; v < range.neighbours.size(); ++v) {
        in.first_to_success[v] += range.first_to_success[v];
        in.neighbours[v] += range.neighbours[v];
      }
      ++in.ranged;
      in.episodes.emplace_back(z.begin(), z.begin() + e.success_step + 1);
      const nlohmann::json& task_card = bundle->manifest()["tasks"][e.task];
      ViewSet views{bundle->views(), {}};
      for (const std::string& v : bundle->views()) {
        views.weights.push_back(task_card.contains("weights") ? task_card["weights"].value(v, 1.0)
                                                              : 1.0);
      }
      RewardParams params;
      params.theta = task_card.value("theta", params.theta);
      if (task_card.contains("theta_frames"))
        params.theta_frames = task_card["theta_frames"].get<std::vector<double>>();
      if (!options.calibration.empty()) {
        // θ from `tevir-train calibrate` in place of the manifest's (what a server config
        // would carry).
        const nlohmann::json& c = calibration.at("tasks").at(e.task);
        params.theta = c.at("theta").get<double>();
        params.theta_frames = options.per_frame_theta && c.contains("theta_frames")
                                  ? c["theta_frames"].get<std::vector<double>>()
                                  : std::vector<double>{};
        params.centred = calibration.value("centred", false);
        params.projection = projection;
      }
      EpisodeReward reward(plan, views, params);
      std::vector<uint32_t> m;
      for (const MultiViewLatent& zt : z) m.push_back(static_cast<uint32_t>(reward.Step(zt).m));
      const UnlockTiming u = MeasureUnlockTiming(m, horizon, e.success_step);
      in.errors.push_back(u.error);
      in.ratios.insert(in.ratios.end(), u.ratios.begin(), u.ratios.end());
    }
    if (i == 0) {
      WriteContactSheet((fs::path(options.out_dir) / ("contact-" + e.task + ".png")).string(),
                        e.task + " seed " + std::to_string(e.seed) + ": \"" + text + "\"", key,
                        plan_images);
    }
  }
  double overall[6] = {0, 0, 0, 0, 0, 0};
  int beating = 0;
  for (const std::string& task : tasks) {
    Sums& s = sums.at(task);
    const double n = s.count, frames = n * (horizon - 1);
    for (auto* v : {&s.model, &s.first, &s.mean})
      for (double& x : *v) x /= n;
    const double values[6] = {MeanFrom1(s.model),    MeanFrom1(s.first),    MeanFrom1(s.mean),
                              s.model_psnr / frames, s.first_psnr / frames, s.mean_psnr / frames};
    metrics["tasks"][task] = {{"model_cosine", values[0]},
                              {"repeat_first_cosine", values[1]},
                              {"mean_expert_cosine", values[2]},
                              {"model_psnr", values[3]},
                              {"repeat_first_psnr", values[4]},
                              {"mean_expert_psnr", values[5]},
                              {"per_frame_cosine", s.model},
                              {"per_frame_repeat_first_cosine", s.first},
                              {"per_frame_mean_expert_cosine", s.mean},
                              {"episodes", s.count}};
    if (inside.count(task) > 0) {
      Inside& in = inside[task];
      for (double& v : in.first_to_success) v /= in.ranged;
      for (double& v : in.neighbours) v /= in.ranged;
      metrics["tasks"][task]["unlock_time_error"] = Number(MeanOf(in.errors));
      metrics["tasks"][task]["unlock_ratio_median"] = Number(Median(in.ratios));
      metrics["tasks"][task]["range"] = {{"first_to_success", in.first_to_success},
                                         {"neighbours", in.neighbours},
                                         {"episodes", in.ranged}};
    }
    const bool beats = values[0] > values[1] && values[0] > values[2];
    beating += beats;
    for (int k = 0; k < 6; ++k) overall[k] += values[k] / static_cast<double>(tasks.size());
    log << "[eval] " << task << ": cosine model " << values[0] << ", repeat-first " << values[1]
        << ", mean-expert " << values[2] << (beats ? "  (beats both)" : "") << "\n";
  }
  metrics["overall"] = {
      {"model_cosine", overall[0]},       {"repeat_first_cosine", overall[1]},
      {"mean_expert_cosine", overall[2]}, {"model_psnr", overall[3]},
      {"repeat_first_psnr", overall[4]},  {"mean_expert_psnr", overall[5]},
      {"tasks_beating_both", beating},    {"plan_ms", plan_ms_sum / std::max(1, plans)}};
  log << "[eval] the model beats both baselines on " << beating << " of " << tasks.size()
      << " tasks\n";
  // The range again with every latent centred on the mean latent of its view over all these
  // frames (one candidate of model v2, docs/reward-quality.md): a shared component that every
  // frame carries makes all cosines high; taking it out shows how far the frames really move.
  {
    std::vector<Eigen::VectorXd> centre;
    size_t frames = 0;
    for (const auto& [task, in] : inside) {
      for (const auto& episode : in.episodes) {
        for (const MultiViewLatent& zt : episode) {
          centre.resize(zt.size());
          for (size_t v = 0; v < zt.size(); ++v) {
            if (centre[v].size() == 0) centre[v] = Eigen::VectorXd::Zero(zt[v].size());
            centre[v] += zt[v].cast<double>();
          }
          ++frames;
        }
      }
    }
    for (Eigen::VectorXd& c : centre) c /= static_cast<double>(std::max<size_t>(frames, 1));
    for (auto& [task, in] : inside) {
      std::vector<double> first(centre.size(), 0.0), neighbours(centre.size(), 0.0);
      for (const auto& episode : in.episodes) {
        std::vector<MultiViewLatent> centred;
        for (const MultiViewLatent& zt : episode) {
          MultiViewLatent c(zt.size());
          for (size_t v = 0; v < zt.size(); ++v) c[v] = zt[v] - centre[v].cast<float>();
          centred.push_back(std::move(c));
        }
        const ViewRange r = MeasureViewRange(centred, static_cast<int>(centred.size()) - 1);
        for (size_t v = 0; v < centre.size(); ++v) {
          first[v] += r.first_to_success[v] / static_cast<double>(in.episodes.size());
          neighbours[v] += r.neighbours[v] / static_cast<double>(in.episodes.size());
        }
      }
      metrics["tasks"][task]["range_centred"] = {{"first_to_success", first},
                                                 {"neighbours", neighbours}};
      in.episodes.clear();
    }
  }
  // Inside the episodes, pooled over tasks. Final M of random and noisy behaviour needs their
  // episodes, which only tevir-eval runs (an expert dataset holds none).
  std::vector<double> errors, ratios;
  for (const auto& [task, in] : inside) {
    errors.insert(errors.end(), in.errors.begin(), in.errors.end());
    ratios.insert(ratios.end(), in.ratios.begin(), in.ratios.end());
  }
  nlohmann::json& ov = metrics["overall"];
  ov["unlock_time_error"] = Number(MeanOf(errors));
  ov["unlock_ratio_median"] = Number(Median(ratios));
  ov["random_final_m"] = nullptr;
  ov["noisy_final_m"] = nullptr;
  // A probe's R² on held-out real and on plan frames, or nulls and the reason it was skipped.
  const auto write_probe = [&ov](const std::string& name, const auto& set) {
    try {
      const auto r = set.Evaluate();
      ov[name + "_r2_real"] = Number(r.r2_real);
      ov[name + "_r2_plan"] = Number(r.r2_plan);
      ov[name] = {{"ridge", r.ridge},
                  {"fit_rows", r.fit_rows},
                  {"heldout_rows", r.heldout_rows},
                  {"plan_rows", r.plan_rows}};
    } catch (const InvalidArgument& ex) {
      ov[name + "_r2_real"] = nullptr;
      ov[name + "_r2_plan"] = nullptr;
      ov[name] = {{"skipped", ex.what()}};
    }
  };
  write_probe("hand_probe", probe);
  write_probe("hand_probe_reencoded", reencoded_probe);
  write_probe("object_probe", object_probe);
  log << "[eval] inside an episode: unlock time error " << ov["unlock_time_error"]
      << ", median u/e " << ov["unlock_ratio_median"] << ", hand probe R² real "
      << ov["hand_probe_r2_real"] << ", plan " << ov["hand_probe_r2_plan"]
      << " (decoded and encoded again " << ov["hand_probe_reencoded_r2_plan"] << ")"
      << ", object probe R² real " << ov["object_probe_r2_real"] << ", plan "
      << ov["object_probe_r2_plan"] << "\n";
  std::ofstream out(fs::path(options.out_dir) / "metrics.json");
  out << metrics.dump(1) << "\n";
  TEVIR_THROW_UNLESS(out.good(), "cannot write ", options.out_dir, "/metrics.json");
  return metrics;
}

nlohmann::json BenchmarkPlan(const PlanBenchOptions& options) {
  TEVIR_THROW_UNLESS(options.runs >= 1, "runs must be >= 1");
  TEVIR_THROW_UNLESS(options.batch >= 1 && options.batch <= 256, "batch must be in [1, 256]");
  const auto bundle = ModelBundle::Load(options.bundle_dir);
  SampleOptions sampling = bundle->default_sampling();
  if (options.ddim_steps > 0) sampling.ddim_steps = options.ddim_steps;
  if (options.guidance >= 0) sampling.guidance = options.guidance;
  // First observations: decoded mean expert frame 0 of the tasks in turn, so the input is a
  // realistic picture without needing the sim.
  const std::vector<std::string> tasks = bundle->task_names();
  std::vector<std::vector<RgbImage>> images;
  std::vector<std::string> texts;
  for (int i = 0; i < options.batch; ++i) {
    const std::string& task = tasks[static_cast<size_t>(i) % tasks.size()];
    images.push_back(bundle->DecodeViews((*bundle->mean_expert(task))[0]));
    texts.push_back(bundle->manifest()["tasks"][task]["text"].get<std::string>());
  }
  double encode = 0, sample = 0, decode = 0, worst = 0;
  for (int r = -1; r < options.runs; ++r) {
    const auto t0 = Clock::now();
    std::vector<MultiViewLatent> firsts;
    for (const auto& views : images) {
      std::vector<const RgbImage*> ptrs;
      for (const RgbImage& im : views) ptrs.push_back(&im);
      firsts.push_back(bundle->EncodeViews(ptrs));
    }
    const double e = Ms(t0);
    std::vector<const MultiViewLatent*> first_ptrs;
    std::vector<uint64_t> seeds;
    for (size_t i = 0; i < firsts.size(); ++i) {
      first_ptrs.push_back(&firsts[i]);
      seeds.push_back(static_cast<uint64_t>((r + 1) * options.batch) + i);
    }
    const auto t1 = Clock::now();
    const auto plans = bundle->GeneratePlans(first_ptrs, texts, seeds, sampling);
    const double s = Ms(t1);
    const auto t2 = Clock::now();
    for (const auto& plan : plans) {
      bundle->DecodeFrames(std::vector<MultiViewLatent>(plan.begin() + 1, plan.end()));
    }
    const double d = Ms(t2);
    if (r < 0) continue;  // warm-up
    encode += e;
    sample += s;
    decode += d;
    worst = std::max(worst, e + s + d);
  }
  const double batch_ms = (encode + sample + decode) / options.runs;
  return {{"bundle", options.bundle_dir},
          {"runs", options.runs},
          {"batch", options.batch},
          {"ddim_steps", sampling.ddim_steps},
          {"guidance", sampling.guidance},
          {"encode_ms", encode / options.runs},
          {"sample_ms", sample / options.runs},
          {"decode_ms", decode / options.runs},
          {"batch_ms", batch_ms},
          {"batch_ms_max", worst},
          {"plan_ms", batch_ms / options.batch},
          {"plans_per_s", 1e3 * options.batch / batch_ms}};
}

}  // namespace tevir
