#include "reward_server/model/train/expert_dataset.h"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "base/check.h"
#include "reward_server/core/episode_metrics.h"
#include "reward_server/core/key_frames.h"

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

std::vector<std::string> DatasetTasks(const std::string& dir) {
  TEVIR_THROW_UNLESS(fs::is_directory(dir), "dataset '", dir, "' is not a folder");
  std::vector<std::string> tasks;
  const fs::path index = fs::path(dir) / "dataset.json";
  if (fs::exists(index)) {
    try {
      std::ifstream in(index);
      tasks = nlohmann::json::parse(in).at("tasks").get<std::vector<std::string>>();
    } catch (const nlohmann::json::exception& e) {
      TEVIR_THROW_UNLESS(false, "dataset: ", index.string(), " is malformed: ", e.what());
    }
  } else {
    for (const auto& entry : fs::directory_iterator(dir)) {
      if (entry.is_directory()) tasks.push_back(entry.path().filename().string());
    }
    std::sort(tasks.begin(), tasks.end());
  }
  TEVIR_THROW_UNLESS(!tasks.empty(), "dataset '", dir, "' holds no task");
  return tasks;
}

std::string SimProgram() {
  std::string program;
  if (const char* env = std::getenv("TEVIR_SIM_BIN"); env != nullptr && *env != '\0') {
    program = env;
  } else {
    std::error_code ec;
    const fs::path self = fs::read_symlink("/proc/self/exe", ec);
    TEVIR_THROW_UNLESS(!ec, "cannot find the running program's folder: ", ec.message());
    program = (self.parent_path() / "tevir-sim").string();
  }
  TEVIR_THROW_UNLESS(::access(program.c_str(), X_OK) == 0, "the dataset collector '", program,
                     "' is not an executable file (build tevir-sim, or set TEVIR_SIM_BIN)");
  return program;
}

void CollectWithSim(const std::vector<std::string>& tasks, int episodes, uint64_t first_seed,
                    int image_size, const std::string& out_dir, int wander, int undone,
                    double undone_spread) {
  TEVIR_THROW_UNLESS(wander >= 0, "wander must be >= 0, got ", wander);
  TEVIR_THROW_UNLESS(undone >= 0, "undone must be >= 0, got ", undone);
  std::string task_list;
  for (const std::string& t : tasks) task_list += (task_list.empty() ? "" : ",") + t;
  std::vector<std::string> args = {SimProgram(),   "collect",
                                   "--out",        out_dir,
                                   "--tasks",      tasks.empty() ? "single" : task_list,
                                   "--episodes",   std::to_string(episodes),
                                   "--first-seed", std::to_string(first_seed),
                                   "--size",       std::to_string(image_size)};
  if (wander > 0) {
    args.push_back("--wander");
    args.push_back(std::to_string(wander));
  }
  if (undone > 0) {
    args.push_back("--undone");
    args.push_back(std::to_string(undone));
    args.push_back("--undone-spread");
    args.push_back(std::to_string(undone_spread));
  }
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int rc = ::posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ);
  TEVIR_THROW_UNLESS(rc == 0, "cannot start ", args[0], ": error ", rc);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    TEVIR_THROW_UNLESS(errno == EINTR, "waiting for ", args[0], " failed: errno ", errno);
  }
  TEVIR_THROW_UNLESS(WIFEXITED(status) && WEXITSTATUS(status) == 0, args[0], " collect failed (",
                     WIFEXITED(status) ? "exit status " : "signal ",
                     WIFEXITED(status) ? WEXITSTATUS(status) : WTERMSIG(status),
                     "); its message is above");
}

std::string ExpertDataOrCollect(const std::string& data_dir, const std::string& out_dir,
                                const std::vector<std::string>& tasks, int episodes,
                                uint64_t first_seed, int image_size, const std::string& who,
                                std::ostream& log) {
  if (!data_dir.empty()) return data_dir;
  const std::string data = (fs::path(out_dir) / "episodes").string();
  log << "[" << who << "] collecting " << episodes << " expert episodes per task (seeds "
      << first_seed << "..) into " << data << " with " << SimProgram() << "\n"
      << std::flush;
  CollectWithSim(tasks, episodes, first_seed, image_size, data);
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

std::vector<std::vector<RgbImage>> LoadEpisodeFrames(const ExpertEpisode& episode,
                                                     const std::vector<std::string>& views,
                                                     int last) {
  TEVIR_THROW_UNLESS(last >= 0 && last < episode.steps, "frame ", last, " of ", episode.dir,
                     " is out of range (", episode.steps, " frames)");
  std::vector<std::vector<RgbImage>> out;
  for (int t = 0; t <= last; ++t) {
    std::vector<RgbImage> frame;
    for (const std::string& view : views)
      frame.push_back(ReadImageFile(FramePath(episode, view, t)));
    out.push_back(std::move(frame));
  }
  return out;
}

namespace {

// The state at every frame of the episode.json trajectory.
std::vector<std::vector<double>> LoadStates(const ExpertEpisode& episode) {
  const fs::path path = fs::path(episode.dir) / "episode.json";
  std::vector<std::vector<double>> out;
  try {
    std::ifstream in(path);
    const nlohmann::json j = nlohmann::json::parse(in);
    for (const nlohmann::json& frame : j.at("trajectory")) {
      out.push_back(frame.at("state").get<std::vector<double>>());
    }
  } catch (const nlohmann::json::exception& ex) {
    TEVIR_THROW_UNLESS(false, "dataset: ", path.string(),
                       " has no readable trajectory: ", ex.what());
  }
  TEVIR_THROW_UNLESS(static_cast<int>(out.size()) == episode.steps, path.string(), ": ", out.size(),
                     " trajectory entries for ", episode.steps, " frames");
  return out;
}

}  // namespace

std::vector<std::array<double, 3>> LoadHandTrajectory(const ExpertEpisode& episode) {
  std::vector<std::array<double, 3>> out;
  for (const std::vector<double>& state : LoadStates(episode)) {
    TEVIR_THROW_UNLESS(state.size() >= 3, episode.dir, "/episode.json: a state of ", state.size(),
                       " values has no hand position");
    out.push_back({state[0], state[1], state[2]});
  }
  return out;
}

std::vector<double> LoadJointTrajectory(const ExpertEpisode& episode) {
  std::vector<double> out;
  for (const std::vector<double>& state : LoadStates(episode)) {
    if (state.size() < 8) return {};
    out.push_back(state[7]);
  }
  return out;
}

std::vector<FrameState> EpisodeStates(const ExpertEpisode& episode) {
  const std::vector<std::vector<double>> states = LoadStates(episode);
  std::vector<FrameState> out;
  std::vector<double> joint;
  for (const std::vector<double>& state : states) {
    TEVIR_THROW_UNLESS(state.size() >= 3, episode.dir, "/episode.json: a state of ", state.size(),
                       " values has no hand position");
    out.push_back({{state[0], state[1], state[2]}, 0.0});
    if (state.size() >= 8) joint.push_back(state[7]);
  }
  const int T = episode.success_step;
  if (joint.size() == states.size() && T >= 1 && static_cast<size_t>(T) < joint.size()) {
    const auto progress = ObjectProgress(joint, T);
    for (size_t t = 0; t < progress.size(); ++t)
      out[t].progress = std::clamp(progress[t][0], 0.0, 1.0);
  }
  return out;
}

double PairTarget(const FrameState& a, const FrameState& b, double progress_scale,
                  double hand_scale) {
  const double dx = a.hand[0] - b.hand[0], dy = a.hand[1] - b.hand[1], dz = a.hand[2] - b.hand[2];
  const double target = 1.0 - progress_scale * std::abs(a.progress - b.progress) -
                        hand_scale * std::sqrt(dx * dx + dy * dy + dz * dz);
  return std::max(-1.0, target);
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
