#include "clients/eval/episode.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <future>
#include <map>
#include <random>

#include "base/check.h"

namespace tevir::eval {
namespace {

// SplitMix64: a small, well-mixed generator whose state the caller keeps.
uint64_t Next(uint64_t* s) {
  uint64_t z = (*s += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

double Uniform(uint64_t* s) { return static_cast<double>(Next(s) >> 11) * 0x1.0p-53; }

double Gaussian(uint64_t* s) {
  const double u1 = std::max(Uniform(s), 1e-300);
  const double u2 = Uniform(s);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

}  // namespace

const char* BehaviourName(Behaviour b) {
  switch (b) {
    case Behaviour::kExpert:
      return "expert";
    case Behaviour::kNoisy:
      return "noisy";
    case Behaviour::kRandom:
      return "random";
    case Behaviour::kMismatched:
      return "mismatched";
  }
  return "?";
}

Behaviour ParseBehaviour(const std::string& name) {
  for (Behaviour b : AllBehaviours()) {
    if (name == BehaviourName(b)) return b;
  }
  TEVIR_THROW_UNLESS(false, "unknown behaviour '", name, "' (expert, noisy, random or mismatched)");
  return Behaviour::kExpert;
}

std::vector<Behaviour> AllBehaviours() {
  return {Behaviour::kExpert, Behaviour::kNoisy, Behaviour::kRandom, Behaviour::kMismatched};
}

std::string MismatchedTask(const std::string& task) {
  static const std::map<std::string, std::string> kPartner = {
      {"drawer-open", "drawer-close"},
      {"drawer-close", "drawer-open"},
      {"door-open", "door-close"},
      {"door-close", "door-open"},
      {"window-open", "window-close"},
      {"window-close", "window-open"},
      {"button-press-topdown", "handle-press"},
      {"button-press", "door-open"},
      {"coffee-button", "window-close"},
      {"handle-press", "button-press-topdown"},
      {"handle-press-side", "drawer-open"},
  };
  auto it = kPartner.find(task);
  TEVIR_THROW_UNLESS(it != kPartner.end(), "no mismatched instruction for task '", task, "'");
  return it->second;
}

std::vector<double> ActionFor(Behaviour b, const msg::Observation& obs, double noise_sigma,
                              uint64_t* rng) {
  if (b == Behaviour::kRandom) {
    std::vector<double> a(4);
    for (double& v : a) v = 2.0 * Uniform(rng) - 1.0;
    return a;
  }
  TEVIR_THROW_UNLESS(obs.expert_action.size() == 4, "the observation carries no expert action (",
                     obs.expert_action.size(), " values): the expert behaviours need tevir-sim");
  std::vector<double> a = obs.expert_action;
  if (b == Behaviour::kNoisy) {
    for (double& v : a) v = std::clamp(v + noise_sigma * Gaussian(rng), -1.0, 1.0);
  }
  return a;
}

EpisodeRecord RunEpisode(clients::SimClient& sim, clients::RewardClient& rewards,
                         const EpisodeRequest& request, const StepCallback& on_step) {
  EpisodeRecord record;
  record.task = request.task;
  record.seed = request.seed;
  record.behaviour = request.behaviour;
  record.text = request.text;
  uint64_t rng = request.seed * 1000003ull + static_cast<uint64_t>(request.behaviour) * 7919ull +
                 std::hash<std::string>()(request.task);

  clients::SimResetSpec spec;
  spec.task_name = request.task;
  spec.seed = request.seed;
  spec.max_steps = request.max_steps;
  spec.text = request.text;
  msg::Observation obs = sim.Reset(spec, request.timeout);
  const std::string source = obs.source;
  const uint64_t episode = obs.episode;

  struct InFlight {
    StepRecord step;
    std::future<msg::Reward> reward;
  };
  std::deque<InFlight> in_flight;
  // Moves the oldest outstanding step into the record (waiting for its reward).
  auto settle_one = [&] {
    InFlight f = std::move(in_flight.front());
    in_flight.pop_front();
    if (!record.error.empty()) return;
    try {
      const msg::Reward r = f.reward.get();
      f.step.total = r.total;
      f.step.dist = r.dist;
      f.step.prog = r.prog;
      f.step.expl = r.expl;
      f.step.m = r.m;
      f.step.h_star = r.h_star;
      record.ret += r.total;
      record.steps.push_back(f.step);
      if (record.steps.size() == 1) {
        // The server publishes the Plan before it answers the first observation; take it now,
        // while it is surely still in the client's cache.
        try {
          record.plan = rewards.WaitForPlan(source, episode, request.timeout);
        } catch (const clients::TimeoutError&) {
          // Reported without plan frames.
        }
      }
      if (on_step) on_step(record, f.step);
    } catch (const std::exception& e) {
      record.error = e.what();
    }
  };
  while (true) {
    InFlight f;
    f.step.step = obs.step;
    f.step.success = obs.has_sparse && obs.sparse_reward > 0.5;
    if (obs.state.size() >= 3) {
      f.step.hand = {obs.state[0], obs.state[1], obs.state[2]};
      f.step.has_hand = true;
    }
    record.success = record.success || f.step.success;
    f.reward = rewards.Expect(source, episode, obs.step, request.timeout);
    in_flight.push_back(std::move(f));
    record.sparse.push_back(obs.has_sparse ? obs.sparse_reward : 0.0);
    if (request.keep_frames)
      record.frames.push_back(DecodeObservation(obs, request.views, request.limits));
    while (!in_flight.empty() && (static_cast<int>(in_flight.size()) > request.window ||
                                  in_flight.front().reward.wait_for(std::chrono::seconds(0)) ==
                                      std::future_status::ready)) {
      settle_one();
    }
    if (obs.last || !record.error.empty()) break;
    obs = sim.Step(ActionFor(request.behaviour, obs, request.noise_sigma, &rng), request.timeout);
  }
  while (!in_flight.empty()) settle_one();
  return record;
}

}  // namespace tevir::eval
