#include "reward_server/model/train/calibration.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <numeric>
#include <sstream>

#include "base/check.h"
#include "reward_server/core/key_frames.h"
#include "reward_server/core/projection.h"
#include "reward_server/core/similarity.h"
#include "reward_server/core/string_list.h"
#include "reward_server/model/bundle.h"
#include "reward_server/model/demonstration.h"
#include "reward_server/model/train/expert_dataset.h"

namespace tevir {
namespace fs = std::filesystem;
namespace {

std::string JoinList(const std::vector<std::string>& items) {
  std::string out;
  for (const std::string& item : items) out += (out.empty() ? "" : ", ") + item;
  return out;
}

// The view weights in the bundle's view order: equal when none are given; otherwise every
// view named, each finite and >= 0, one > 0.
std::vector<double> ViewWeights(const std::map<std::string, double>& given,
                                const std::vector<std::string>& views) {
  if (given.empty()) return std::vector<double>(views.size(), 1.0);
  std::vector<double> w;
  double sum = 0.0;
  for (const std::string& v : views) {
    const auto it = given.find(v);
    TEVIR_THROW_UNLESS(it != given.end(), "--weights names no weight for the view '", v,
                       "' (the bundle's views: ", JoinList(views), ")");
    TEVIR_THROW_UNLESS(std::isfinite(it->second) && it->second >= 0, "--weights: the weight of '",
                       v, "' must be finite and >= 0");
    w.push_back(it->second);
    sum += it->second;
  }
  for (const auto& [name, weight] : given) {
    TEVIR_THROW_UNLESS(std::find(views.begin(), views.end(), name) != views.end(),
                       "--weights names '", name, "', not a view of the bundle (", JoinList(views),
                       ")");
  }
  TEVIR_THROW_UNLESS(sum > 0, "--weights: at least one view's weight must be > 0");
  return w;
}

double Quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const size_t i = static_cast<size_t>(pos);
  const double f = pos - static_cast<double>(i);
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

// The success term's θ: a point of the gap between the first frame's similarity to the final
// plan frame (max over episodes) and how close the expert gets (a low quantile), `position` of
// the way up (0.5: the middle); just under the latter where the two overlap.
double InGap(double max_start, double low_reach, double position) {
  return max_start < low_reach ? max_start + position * (low_reach - max_start) : low_reach - 0.002;
}

}  // namespace

std::map<std::string, double> ParseViewWeights(const std::string& text) {
  std::map<std::string, double> out;
  for (const std::string& item : SplitList(text)) {
    const size_t eq = item.find('=');
    TEVIR_THROW_UNLESS(eq != std::string::npos && eq > 0 && eq + 1 < item.size(), "--weights: '",
                       item, "' is not view=weight");
    const std::string view = item.substr(0, eq), number = item.substr(eq + 1);
    char* end = nullptr;
    const double w = std::strtod(number.c_str(), &end);
    TEVIR_THROW_UNLESS(end != number.c_str() && *end == '\0', "--weights: '", item,
                       "' has no number after '='");
    TEVIR_THROW_UNLESS(out.emplace(view, w).second, "--weights names the view '", view, "' twice");
  }
  return out;
}

nlohmann::json CalibrateTheta(const CalibrationOptions& options, std::ostream& log) {
  TEVIR_THROW_UNLESS(!options.out_dir.empty(), "an output folder (--out) is needed");
  TEVIR_THROW_UNLESS(options.episodes >= 1, "episodes must be >= 1");
  TEVIR_THROW_UNLESS(std::isfinite(options.reach_margin) && options.reach_margin >= 0,
                     "reach_margin must be finite and >= 0");
  TEVIR_THROW_UNLESS(options.success_gap >= 0 && options.success_gap < 1,
                     "success_gap must be in [0, 1)");
  TEVIR_THROW_UNLESS(options.key_quantile >= 0 && options.key_quantile <= 1 &&
                         options.reach_quantile >= 0 && options.reach_quantile <= 1,
                     "the quantiles must be in [0, 1]");
  const auto bundle = ModelBundle::Load(options.bundle_dir);
  const ModelBundle::Encoder which = bundle->EncoderFor(options.fast_encoder, options.continuous);
  const std::vector<double> weights = ViewWeights(options.weights, bundle->views());
  const auto similarity = [&weights](const MultiViewLatent& a, const MultiViewLatent& b) {
    return ViewSimilarity(a, b, weights);
  };
  std::vector<std::string> tasks = options.tasks;
  if (tasks.empty()) tasks = bundle->task_names();
  fs::create_directories(options.out_dir);
  const std::string data =
      ExpertDataOrCollect(options.data_dir, options.out_dir, tasks, options.episodes,
                          options.first_seed, bundle->image_size(), "calibrate", log);
  const auto episodes = ListExpertDataset(data, tasks);
  std::shared_ptr<const LatentProjection> projection;
  if (!options.projection.empty()) {
    projection = LoadProjection(options.projection);
    projection->CheckFits(bundle->views(), {});
  }
  SampleOptions sampling = bundle->default_sampling();
  if (options.ddim_steps > 0) sampling.ddim_steps = options.ddim_steps;
  nlohmann::json out;
  out["bundle"] = options.bundle_dir;
  out["ddim_steps"] = sampling.ddim_steps;
  out["fast_encoder"] = options.fast_encoder;
  out["continuous"] = options.continuous;
  out["centred"] = options.centred;
  out["success_gap"] = options.success_gap;
  if (projection) out["projection"] = fs::absolute(options.projection).lexically_normal().string();
  // The weights σ was measured with, equal ones included: a tasks entry without `weights`
  // takes the server's per-task defaults (the paper's weights, docs/reward.md), which would
  // test these θ on another σ.
  std::string weights_yaml;
  for (size_t v = 0; v < weights.size(); ++v) {
    out["weights"][bundle->views()[v]] = weights[v];
    char w[64];
    std::snprintf(w, sizeof(w), "%s%s: %g", v ? ", " : "", bundle->views()[v].c_str(), weights[v]);
    weights_yaml += w;
  }
  weights_yaml = ", weights: {" + weights_yaml + "}";
  out["data"] = data;
  std::map<std::string, std::vector<double>> reach, start;
  // Per task and plan frame h: the frame's reach, max_t σ(z_t, ẑ_h) over the episode, and its
  // value at the expert's time, max_{t <= k_h} σ(z_t, ẑ_h) with k_h the key frame's step.
  std::map<std::string, std::vector<std::vector<double>>> frame_reach, frame_at_key;
  std::map<std::string, int> used;
  for (const ExpertEpisode& e : episodes) {
    if (used[e.task]++ >= options.episodes) continue;
    const Demonstration demo = LoadDemonstration(e.dir, bundle->views());
    std::vector<MultiViewLatent> z;
    for (int t = 0; t <= e.last_useful_step(); ++t) {
      std::vector<const RgbImage*> views;
      for (const RgbImage& im : demo.frames[t]) views.push_back(&im);
      z.push_back(bundle->EncodeViews(views, which));
    }
    SampleOptions o = sampling;
    o.seed = e.seed;
    const std::string text = bundle->manifest()["tasks"].contains(e.task)
                                 ? bundle->manifest()["tasks"][e.task]["text"].get<std::string>()
                                 : e.text;
    // With continuous latents the plan is conditioned on, and starts from, the first frame's
    // codes, as the server's plans are (DiffusionPlanSource's snap_first).
    auto plan = bundle->GeneratePlan(options.continuous ? bundle->SnapViews(z[0]) : z[0], text, o);
    if (options.centred) {
      const MultiViewLatent centre = MeanOfFrames(plan);
      for (MultiViewLatent& frame : plan) frame = Subtract(frame, centre);
      for (MultiViewLatent& zt : z) zt = Subtract(zt, centre);
    }
    if (projection) {
      for (MultiViewLatent& frame : plan) frame = projection->Apply(frame);
      for (MultiViewLatent& zt : z) zt = projection->Apply(zt);
    }
    const std::vector<int> keys =
        KeyFrameIndices(static_cast<int>(z.size()) - 1, static_cast<int>(plan.size()));
    auto& fr = frame_reach[e.task];
    auto& fk = frame_at_key[e.task];
    fr.resize(plan.size());
    fk.resize(plan.size());
    double min_reach = 1.0;
    for (size_t h = 1; h < plan.size(); ++h) {
      double best = -1.0, at_key = -1.0;
      for (size_t t = 0; t < z.size(); ++t) {
        const double s = similarity(z[t], plan[h]);
        best = std::max(best, s);
        if (static_cast<int>(t) <= keys[h]) at_key = std::max(at_key, s);
      }
      min_reach = std::min(min_reach, best);
      fr[h].push_back(best);
      fk[h].push_back(at_key);
    }
    reach[e.task].push_back(min_reach);
    start[e.task].push_back(similarity(z[0], plan.back()));
  }
  std::ostringstream yaml;
  yaml << "# θ per task for " << options.bundle_dir << ", from `tevir-train calibrate` on " << data
       << " (docs/model.md)\ntasks:\n";
  for (const std::string& task : tasks) {
    TEVIR_THROW_UNLESS(!reach[task].empty(), "no episodes of ", task, " in ", data);
    const double max_start = *std::max_element(start[task].begin(), start[task].end());
    const double low_reach = Quantile(reach[task], 0.1);
    const bool separable = max_start < low_reach;
    const double theta = InGap(max_start, low_reach, 0.5);
    // Per-frame thresholds (model v2): frame h's θ_h is the median over episodes of the
    // similarity the expert has reached by the key frame's own step, so frame h + 1 unlocks
    // about when the expert gets there; capped below the lowest reach of that frame (by
    // default), so that every calibration episode still passes it. θ_{H−1} (the success term)
    // keeps the middle of the start/reach gap, now of the final frame alone; θ_0 is never
    // tested below 1 (σ(z_0, ẑ_0) = 1) and takes θ_1.
    const auto& fr = frame_reach[task];
    const auto& fk = frame_at_key[task];
    const size_t horizon = fr.size();
    std::vector<double> frames(horizon, theta);
    for (size_t h = 1; h + 1 < horizon; ++h) {
      frames[h] = std::min(Quantile(fk[h], options.key_quantile),
                           Quantile(fr[h], options.reach_quantile) - options.reach_margin);
    }
    if (horizon >= 2) {
      frames[horizon - 1] = InGap(max_start, Quantile(fr[horizon - 1], 0.1), options.success_gap);
      frames[0] = horizon > 2 ? frames[1] : frames[horizon - 1];
    }
    out["tasks"][task] = {
        {"theta", theta},
        {"theta_frames", frames},
        {"separable", separable},
        {"max_start", max_start},
        {"reach_p10", low_reach},
        {"reach_mean", std::accumulate(reach[task].begin(), reach[task].end(), 0.0) /
                           static_cast<double>(reach[task].size())},
        {"episodes", reach[task].size()},
        // Per frame h (index 0 unused), per episode: the reach and the value by the key frame.
        {"frame_reach", fr},
        {"frame_at_key", fk}};
    char line[160];
    std::snprintf(line, sizeof(line), "  %s: {theta: %.4f, theta_frames: [", task.c_str(), theta);
    yaml << line;
    for (size_t h = 0; h < frames.size(); ++h) {
      std::snprintf(line, sizeof(line), "%s%.4f", h ? ", " : "", frames[h]);
      yaml << line;
    }
    yaml << "]" << weights_yaml << (options.centred ? ", centred: true" : "")
         << (projection ? ", projection: " + out["projection"].get<std::string>() : "") << "}"
         << (separable ? "" : "   # start and reach overlap: theta = reach p10 - 0.002") << "\n";
    log << "[calibrate] " << task << ": start max " << max_start << ", reach p10 " << low_reach
        << " -> theta " << theta << (separable ? "" : " (overlap)") << "\n";
  }
  std::ofstream(fs::path(options.out_dir) / "calibration.json") << out.dump(1) << "\n";
  std::ofstream y(fs::path(options.out_dir) / "tasks.yaml");
  y << yaml.str();
  TEVIR_THROW_UNLESS(y.good(), "cannot write ", options.out_dir, "/tasks.yaml");
  return out;
}

}  // namespace tevir
