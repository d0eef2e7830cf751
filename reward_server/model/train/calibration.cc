#include "reward_server/model/train/calibration.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <numeric>
#include <sstream>

#include "reward_server/core/check.h"
#include "reward_server/core/similarity.h"
#include "reward_server/model/bundle.h"
#include "reward_server/model/demonstration.h"
#include "reward_server/model/train/expert_dataset.h"

namespace tevir {
namespace fs = std::filesystem;
namespace {

// σ with equal view weights (the calibration's assumption).
double Similarity(const MultiViewLatent& a, const MultiViewLatent& b) {
  return ViewSimilarity(a, b, std::vector<double>(a.size(), 1.0));
}

double Quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const size_t i = static_cast<size_t>(pos);
  const double f = pos - static_cast<double>(i);
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

}  // namespace

nlohmann::json CalibrateTheta(const CalibrationOptions& options, std::ostream& log) {
  TEVIR_THROW_UNLESS(!options.out_dir.empty(), "an output folder (--out) is needed");
  TEVIR_THROW_UNLESS(options.episodes >= 1, "episodes must be >= 1");
  const auto bundle = ModelBundle::Load(options.bundle_dir);
  std::vector<std::string> tasks = options.tasks;
  if (tasks.empty()) tasks = bundle->text_classes();
  fs::create_directories(options.out_dir);
  const std::string data =
      ExpertDataOrCollect(options.data_dir, options.out_dir, tasks, options.episodes,
                          options.first_seed, bundle->image_size(), "calibrate", log);
  const auto episodes = ListExpertDataset(data, tasks);
  const SampleOptions sampling = bundle->default_sampling();
  nlohmann::json out;
  out["bundle"] = options.bundle_dir;
  out["data"] = data;
  std::map<std::string, std::vector<double>> reach, start;
  std::map<std::string, int> used;
  for (const ExpertEpisode& e : episodes) {
    if (used[e.task]++ >= options.episodes) continue;
    const Demonstration demo = LoadDemonstration(e.dir, bundle->views());
    std::vector<MultiViewLatent> z;
    for (int t = 0; t <= e.last_useful_step(); ++t) {
      std::vector<const RgbImage*> views;
      for (const RgbImage& im : demo.frames[t]) views.push_back(&im);
      z.push_back(bundle->EncodeViews(views));
    }
    SampleOptions o = sampling;
    o.seed = e.seed;
    const std::string text = bundle->manifest()["tasks"].contains(e.task)
                                 ? bundle->manifest()["tasks"][e.task]["text"].get<std::string>()
                                 : e.text;
    const auto plan = bundle->GeneratePlan(z[0], text, o);
    double min_reach = 1.0;
    for (size_t h = 1; h < plan.size(); ++h) {
      double best = -1.0;
      for (const MultiViewLatent& zt : z) best = std::max(best, Similarity(zt, plan[h]));
      min_reach = std::min(min_reach, best);
    }
    reach[e.task].push_back(min_reach);
    start[e.task].push_back(Similarity(z[0], plan.back()));
  }
  std::ostringstream yaml;
  yaml << "# θ per task for " << options.bundle_dir << ", from `tevir-train calibrate` on " << data
       << " (docs/model.md)\ntasks:\n";
  for (const std::string& task : tasks) {
    TEVIR_THROW_UNLESS(!reach[task].empty(), "no episodes of ", task, " in ", data);
    const double max_start = *std::max_element(start[task].begin(), start[task].end());
    const double low_reach = Quantile(reach[task], 0.1);
    const bool separable = max_start < low_reach;
    const double theta = separable ? 0.5 * (max_start + low_reach) : low_reach - 0.002;
    out["tasks"][task] = {
        {"theta", theta},
        {"separable", separable},
        {"max_start", max_start},
        {"reach_p10", low_reach},
        {"reach_mean", std::accumulate(reach[task].begin(), reach[task].end(), 0.0) /
                           static_cast<double>(reach[task].size())},
        {"episodes", reach[task].size()}};
    char line[160];
    std::snprintf(line, sizeof(line), "  %s: {theta: %.4f}%s\n", task.c_str(), theta,
                  separable ? "" : "   # start and reach overlap: theta = reach p10 - 0.002");
    yaml << line;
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
