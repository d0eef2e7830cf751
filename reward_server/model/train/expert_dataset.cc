#include "reward_server/model/train/expert_dataset.h"

#include <cstdio>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "reward_server/core/check.h"
#include "reward_server/core/key_frames.h"
#include "sim_bridge/collector.h"

namespace tevir {
namespace fs = std::filesystem;
namespace {

std::string FramePath(const ExpertEpisode& e, const std::string& view, int t) {
  char name[32];
  std::snprintf(name, sizeof(name), "%06d.png", t);
  return (fs::path(e.dir) / view / name).string();
}

}  // namespace

std::vector<ExpertEpisode> ListExpertDataset(const std::string& dir,
                                             const std::vector<std::string>& tasks) {
  TEVIR_THROW_UNLESS(fs::is_directory(dir), "dataset '", dir, "' is not a folder");
  std::vector<ExpertEpisode> out;
  for (const std::string& task : tasks) {
    const fs::path task_dir = fs::path(dir) / task;
    TEVIR_THROW_UNLESS(fs::is_directory(task_dir), "dataset '", dir, "' has no task '", task,
                       "' (expected the folder ", task_dir.string(), ")");
    std::vector<fs::path> episodes;
    for (const auto& entry : fs::directory_iterator(task_dir)) {
      if (entry.is_directory() && fs::exists(entry.path() / "episode.json")) {
        episodes.push_back(entry.path());
      }
    }
    std::sort(episodes.begin(), episodes.end());
    TEVIR_THROW_UNLESS(!episodes.empty(), "dataset '", dir, "': task '", task, "' has no episodes");
    for (const fs::path& p : episodes) {
      ExpertEpisode e;
      e.task = task;
      e.dir = p.string();
      try {
        std::ifstream in(p / "episode.json");
        const nlohmann::json j = nlohmann::json::parse(in);
        e.seed = j.at("seed").get<uint64_t>();
        e.text = j.value("text", "");
        e.steps = j.at("steps").get<int>();
        e.success_step = j.value("success_step", -1);
      } catch (const nlohmann::json::exception& ex) {
        TEVIR_THROW_UNLESS(false, "dataset: ", (p / "episode.json").string(),
                           " is malformed: ", ex.what());
      }
      TEVIR_THROW_UNLESS(e.steps >= 1 && e.success_step < e.steps,
                         "dataset: ", (p / "episode.json").string(), " has steps ", e.steps,
                         " and success_step ", e.success_step);
      out.push_back(std::move(e));
    }
  }
  return out;
}

std::string ExpertDataOrCollect(const std::string& data_dir, const std::string& out_dir,
                                const std::vector<std::string>& tasks, int episodes,
                                uint64_t first_seed, int image_size, const std::string& who,
                                std::ostream& log) {
  if (!data_dir.empty()) return data_dir;
  const std::string data = (fs::path(out_dir) / "episodes").string();
  sim::CollectOptions c;
  c.tasks = tasks;
  c.episodes = episodes;
  c.first_seed = first_seed;
  c.image_size = image_size;
  c.out_dir = data;
  log << "[" << who << "] collecting " << episodes << " expert episodes per task (seeds "
      << first_seed << "..) into " << data << "\n"
      << std::flush;
  sim::CollectDataset(c);
  return data;
}

std::vector<std::vector<RgbImage>> LoadKeyFrames(const ExpertEpisode& episode,
                                                 const std::vector<std::string>& views,
                                                 int horizon) {
  std::vector<std::vector<RgbImage>> out;
  for (int t : KeyFrameIndices(episode.last_useful_step(), horizon)) {
    std::vector<RgbImage> frame;
    for (const std::string& view : views)
      frame.push_back(ReadImageFile(FramePath(episode, view, t)));
    out.push_back(std::move(frame));
  }
  return out;
}

std::vector<RgbImage> LoadFrames(const ExpertEpisode& episode,
                                 const std::vector<std::string>& views, int stride) {
  TEVIR_THROW_UNLESS(stride >= 1, "stride must be >= 1");
  std::vector<RgbImage> out;
  for (int t = 0; t < episode.steps; t += stride) {
    for (const std::string& view : views) out.push_back(ReadImageFile(FramePath(episode, view, t)));
  }
  return out;
}

}  // namespace tevir
