#include "reward_server/model/train/projection_fit.h"

#include <chrono>
#include <map>

#include "base/check.h"
#include "reward_server/model/bundle.h"
#include "reward_server/model/demonstration.h"
#include "reward_server/model/train/expert_dataset.h"

namespace tevir {

nlohmann::json FitProjectionFromData(const ProjectionFitOptions& options, std::ostream& log) {
  TEVIR_THROW_UNLESS(!options.data_dir.empty(), "a dataset (--data) is needed");
  TEVIR_THROW_UNLESS(!options.out_path.empty(), "an output file (--out) is needed");
  TEVIR_THROW_UNLESS(options.episodes >= 1, "episodes must be >= 1");
  options.fit.Validate();
  const auto bundle = ModelBundle::Load(options.bundle_dir);
  const ModelBundle::Encoder which = bundle->EncoderFor(options.fast_encoder);
  const std::vector<std::string> tasks =
      options.tasks.empty() ? DatasetTasks(options.data_dir) : options.tasks;
  const auto listed = ListExpertDataset(options.data_dir, tasks);
  std::map<std::string, int> task_id, used;
  for (const std::string& t : tasks) task_id.try_emplace(t, static_cast<int>(task_id.size()));
  std::vector<PhaseEpisode> episodes;
  size_t frames = 0;
  const auto start = std::chrono::steady_clock::now();
  for (const ExpertEpisode& e : listed) {
    if (used[e.task]++ >= options.episodes) continue;
    TEVIR_THROW_UNLESS(e.success_step >= 0, "episode ", e.dir,
                       " never succeeded; the phase fit needs expert episodes");
    const Demonstration demo = LoadDemonstration(e.dir, bundle->views());
    PhaseEpisode ep;
    ep.task = task_id.at(e.task);
    for (int t = 0; t <= e.last_useful_step(); ++t) {
      std::vector<const RgbImage*> views;
      for (const RgbImage& im : demo.frames[t]) views.push_back(&im);
      ep.latents.push_back(bundle->EncodeViews(views, which));
    }
    frames += ep.latents.size();
    episodes.push_back(std::move(ep));
    if (episodes.size() % 20 == 0) {
      log << "[project] encoded " << episodes.size() << " episodes (" << frames << " frames)\n";
    }
  }
  TEVIR_THROW_UNLESS(!episodes.empty(), "no episodes of these tasks in ", options.data_dir);
  const double encode_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  log << "[project] " << episodes.size() << " episodes, " << frames << " frames encoded in "
      << encode_s << " s; fitting\n";
  LatentProjection projection = FitPhaseProjection(episodes, bundle->views(), options.fit);
  projection.note += ", bundle " + options.bundle_dir + ", data " + options.data_dir;
  SaveProjection(projection, options.out_path);
  nlohmann::json out;
  out["episodes"] = episodes.size();
  out["frames"] = frames;
  out["tasks"] = tasks;
  out["bins"] = options.fit.bins;
  out["dims"] = options.fit.dims;
  out["ridge"] = options.fit.ridge;
  out["encode_s"] = encode_s;
  out["note"] = projection.note;
  log << "[project] wrote " << options.out_path << "\n";
  return out;
}

}  // namespace tevir
