#include "sim_bridge/evaluate.h"

#include <algorithm>
#include <random>

#include "base/check.h"

namespace tevir::sim {

EvalResult EvaluatePolicy(const std::string& task, const std::string& policy, int episodes,
                          uint64_t first_seed, const SimOptions& options) {
  TEVIR_THROW_UNLESS(policy == "expert" || policy == "random" || policy == "noisy",
                     "unknown policy '", policy, "' (expert, random, noisy)");
  TEVIR_THROW_UNLESS(episodes >= 1, "episodes must be >= 1, got ", episodes);
  SimEnv env(task, options);
  EvalResult r;
  r.task = task;
  r.policy = policy;
  double steps = 0.0;
  for (int e = 0; e < episodes; ++e) {
    const uint64_t seed = first_seed + static_cast<uint64_t>(e);
    env.Reset(seed);
    std::mt19937_64 rng(seed * 6364136223846793005ull + 1442695040888963407ull);
    std::uniform_real_distribution<double> uniform(-1.0, 1.0);
    std::normal_distribution<double> noise(0.0, 0.2);
    while (!env.done() && !env.ever_success()) {
      std::array<double, 4> a{};
      if (policy == "random") {
        for (double& x : a) x = uniform(rng);
      } else {
        a = env.ExpertAction();
        if (policy == "noisy") {
          for (double& x : a) x = std::clamp(x + noise(rng), -1.0, 1.0);
        }
      }
      env.Step(a);
    }
    ++r.episodes;
    if (env.ever_success()) {
      ++r.successes;
      steps += env.first_success_step();
    }
  }
  r.success_rate = static_cast<double>(r.successes) / r.episodes;
  r.mean_success_step = r.successes > 0 ? steps / r.successes : 0.0;
  return r;
}

}  // namespace tevir::sim
