#include "sim_bridge/collector.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "base/check.h"
#include "reward_server/model/demonstration.h"
#include "sim_bridge/renderer.h"

namespace tevir::sim {

Wanderer::Wanderer(uint64_t seed)
    : Wanderer(seed, {kLow[0], kLow[1], kLow[2]}, {kHigh[0], kHigh[1], kHigh[2]}) {}

Wanderer::Wanderer(uint64_t seed, const std::array<double, 3>& low,
                   const std::array<double, 3>& high)
    : rng_(seed) {
  for (int i = 0; i < 3; ++i) {
    const double floor = i == 2 ? std::min(kLow[i], kUndoneLowZ) : kLow[i];
    low_[i] = std::clamp(low[i], floor, kHigh[i]);
    high_[i] = std::clamp(high[i], low_[i], kHigh[i]);
  }
  Draw();
}

void Wanderer::Draw() {
  for (int i = 0; i < 3; ++i) {
    waypoint_[i] = std::uniform_real_distribution<double>(low_[i], high_[i])(rng_);
  }
  gripper_ = std::bernoulli_distribution(0.5)(rng_) ? 1.0 : -1.0;
  steps_ = 0;
}

std::array<double, 4> Wanderer::Action(const std::array<double, 3>& hand) {
  double distance = 0;
  for (int i = 0; i < 3; ++i) distance += (waypoint_[i] - hand[i]) * (waypoint_[i] - hand[i]);
  if (std::sqrt(distance) < 0.02 || steps_ >= 25) Draw();
  ++steps_;
  std::array<double, 4> a{};
  // 1 cm per unit action per env step (SimEnv): half the remaining way, at most 1 cm.
  for (int i = 0; i < 3; ++i) a[i] = std::clamp(50.0 * (waypoint_[i] - hand[i]), -1.0, 1.0);
  a[3] = gripper_;
  return a;
}

std::vector<CollectSummary> CollectDataset(
    const CollectOptions& options,
    const std::function<void(const std::string&, int, int)>& progress) {
  namespace fs = std::filesystem;
  TEVIR_THROW_UNLESS(!options.out_dir.empty(), "collect needs an output folder");
  TEVIR_THROW_UNLESS(options.episodes >= 1, "episodes must be >= 1");
  TEVIR_THROW_UNLESS(options.wander >= 0, "wander must be >= 0");
  TEVIR_THROW_UNLESS(options.undone >= 0, "undone must be >= 0");
  TEVIR_THROW_UNLESS(std::isfinite(options.undone_spread) && options.undone_spread > 0,
                     "undone_spread must be > 0");
  const std::vector<std::string> views = {"left", "top", "close"};
  std::vector<CollectSummary> summaries;
  for (const std::string& task : options.tasks) {
    SimEnv env(task, options.sim);
    Renderer renderer(env.model(), options.image_size, options.image_size, views);
    CollectSummary summary;
    summary.task = task;
    double success_steps = 0.0;
    for (int e = 0; e < options.episodes; ++e) {
      const uint64_t seed = options.first_seed + static_cast<uint64_t>(e);
      env.Reset(seed);
      Demonstration demo;
      demo.views = views;
      demo.text = env.text();
      nlohmann::json steps = nlohmann::json::array();
      auto record = [&](const std::array<double, 4>* action) {
        demo.frames.push_back(renderer.Render(env.model(), env.data()));
        nlohmann::json s = {
            {"step", env.step()}, {"state", env.State()}, {"success", env.success()}};
        if (action != nullptr) s["action"] = *action;
        steps.push_back(s);
      };
      record(nullptr);
      while (!env.done()) {
        const std::array<double, 4> a = env.ExpertAction();
        env.Step(a);
        record(&a);
        if (options.after_success >= 0 && env.first_success_step() >= 0 &&
            env.step() - env.first_success_step() >= options.after_success) {
          break;
        }
      }
      int wander_from = -1;
      if (options.wander > 0 && env.first_success_step() >= 0) {
        wander_from = static_cast<int>(demo.frames.size());
        Wanderer wanderer(seed * 0x9E3779B97F4A7C15ull + 0x77616E64ull);
        for (int k = 0; k < options.wander; ++k) {
          const std::vector<double> state = env.State();
          const std::array<double, 4> a = wanderer.Action({state[0], state[1], state[2]});
          env.Step(a);
          record(&a);
        }
      }
      demo.success_step = env.first_success_step();
      // Undone frames: the same reset again, the hand around where the expert's was at the
      // success, the object as the hand leaves it (recorded in `state`, not assumed untouched).
      int undone_from = -1;
      if (options.undone > 0 && demo.success_step >= 0) {
        undone_from = static_cast<int>(demo.frames.size());
        const std::vector<double> at_success =
            steps[static_cast<size_t>(demo.success_step)]["state"].get<std::vector<double>>();
        std::array<double, 3> low{}, high{};
        for (int i = 0; i < 3; ++i) {
          low[i] = at_success[static_cast<size_t>(i)] - options.undone_spread;
          high[i] = at_success[static_cast<size_t>(i)] + options.undone_spread;
        }
        env.Reset(seed);
        Wanderer wanderer(seed * 0x9E3779B97F4A7C15ull + 0x756E646Full, low, high);
        record(nullptr);
        for (int k = 1; k < options.undone && !env.done(); ++k) {
          const std::vector<double> state = env.State();
          const std::array<double, 4> a = wanderer.Action({state[0], state[1], state[2]});
          env.Step(a);
          record(&a);
        }
      }
      char name[16];
      std::snprintf(name, sizeof(name), "%06llu", static_cast<unsigned long long>(seed));
      const fs::path dir = fs::path(options.out_dir) / task / name;
      SaveDemonstration(dir.string(), demo);
      // Extend episode.json with the task, seed and per-step record.
      nlohmann::json meta = {{"task", task},
                             {"seed", seed},
                             {"text", env.text()},
                             {"success_step", demo.success_step},
                             {"views", views},
                             {"steps", demo.frames.size()},
                             {"image_size", options.image_size},
                             {"action_repeat", options.sim.action_repeat},
                             {"wander_from", wander_from},
                             {"undone_from", undone_from},
                             {"trajectory", steps}};
      std::ofstream out(dir / "episode.json");
      out << meta.dump() << "\n";
      TEVIR_THROW_UNLESS(out.good(), "cannot write ", (dir / "episode.json").string());
      ++summary.episodes;
      summary.frames += demo.frames.size();
      if (demo.success_step >= 0) {
        ++summary.successes;
        success_steps += demo.success_step;
      }
      if (progress) progress(task, e + 1, options.episodes);
    }
    summary.mean_success_step = summary.successes > 0 ? success_steps / summary.successes : 0.0;
    summaries.push_back(summary);
  }
  // The dataset's index: its tasks in the order collected (a bundle trained on it numbers its
  // text classes in this order), so that readers need not know the sim's task list.
  const nlohmann::json index = {{"tasks", options.tasks},
                                {"episodes", options.episodes},
                                {"first_seed", options.first_seed},
                                {"image_size", options.image_size},
                                {"after_success", options.after_success},
                                {"wander", options.wander},
                                {"undone", options.undone},
                                {"undone_spread", options.undone_spread},
                                {"views", views}};
  std::ofstream out(fs::path(options.out_dir) / "dataset.json");
  out << index.dump(1) << "\n";
  TEVIR_THROW_UNLESS(out.good(), "cannot write ", options.out_dir, "/dataset.json");
  return summaries;
}

}  // namespace tevir::sim
