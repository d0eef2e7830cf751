#include "clients/rl/trace.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "base/check.h"

namespace tevir::rl {

using nlohmann::json;

json TraceStep(int t, const std::vector<double>* action, const StepOutcome& out) {
  json row = {{"t", t}, {"state", out.state}, {"success", out.success}};
  if (action != nullptr) row["action"] = *action;
  if (t == 0) return row;  // a reset: no transition into it, no Reward awaited
  row["rewarded"] = out.rewarded;
  if (out.rewarded) {
    row["total"] = out.parts.total;
    row["dist"] = out.parts.dist;
    row["prog"] = out.parts.prog;
    row["expl"] = out.parts.expl;
    row["m"] = out.parts.m;
    row["h_star"] = out.parts.h_star;
    row["shaped"] = out.parts.shaped;
    if (out.parts.oracle_m > 0) {  // mode state-oracle: its reward and pointer
      row["oracle"] = out.parts.oracle;
      row["oracle_m"] = out.parts.oracle_m;
    }
  } else {
    row["status"] = out.lost ? "LOST" : msg::StatusName(out.status);
  }
  return row;
}

TracePolicy ParseHoldPolicy(const std::string& arg) {
  const std::string prefix = "hold:";
  TEVIR_THROW_UNLESS(arg.rfind(prefix, 0) == 0, "a hold policy is 'hold:X,Y,Z', not '", arg, "'");
  TracePolicy p;
  p.kind = TracePolicy::kHold;
  p.name = arg;
  std::stringstream points(arg.substr(prefix.size()));
  std::string point;
  std::vector<std::vector<double>> all;
  while (std::getline(points, point, '/')) {
    std::stringstream in(point);
    std::string part;
    std::vector<double> target;
    while (std::getline(in, part, ',')) {
      size_t used = 0;
      double v = 0.0;
      try {
        v = std::stod(part, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      TEVIR_THROW_UNLESS(used == part.size() && !part.empty() && std::isfinite(v), "'", arg, "': '",
                         part, "' is not a number");
      target.push_back(v);
    }
    TEVIR_THROW_UNLESS(!target.empty(), "'", arg, "' names an empty point");
    TEVIR_THROW_UNLESS(all.empty() || target.size() == all.front().size(), "'", arg,
                       "': its points have different lengths");
    all.push_back(std::move(target));
  }
  TEVIR_THROW_UNLESS(!all.empty() && arg.back() != '/', "'", arg, "' names no target");
  p.hold = all.back();
  all.pop_back();
  p.via = std::move(all);
  return p;
}

TracePolicy ParseReplayPolicy(const std::string& arg) {
  const std::string prefix = "replay:";
  TEVIR_THROW_UNLESS(arg.rfind(prefix, 0) == 0 && arg.size() > prefix.size(),
                     "a replay policy is 'replay:FILE', not '", arg, "'");
  const std::string path = arg.substr(prefix.size());
  std::ifstream in(path);
  TEVIR_THROW_UNLESS(in.good(), "cannot read the trace '", path, "'");
  TracePolicy p;
  p.kind = TracePolicy::kReplay;
  p.name = arg;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (line.empty()) continue;
    try {
      const json e = json::parse(line);
      const uint64_t seed = e.at("seed").get<uint64_t>();
      std::vector<std::vector<double>> actions;
      for (const json& s : e.at("steps")) {
        if (s.contains("action")) actions.push_back(s["action"].get<std::vector<double>>());
      }
      TEVIR_THROW_UNLESS(p.replay.emplace(seed, std::move(actions)).second, "'", path, "' line ", n,
                         ": seed ", seed, " appears twice");
    } catch (const json::exception& e) {
      TEVIR_THROW_UNLESS(false, "'", path, "' line ", n, " is not a trace episode: ", e.what());
    }
  }
  TEVIR_THROW_UNLESS(!p.replay.empty(), "the trace '", path, "' holds no episode");
  return p;
}

TracePolicy LoadActorPolicy(const std::string& run_dir, SacConfig sac) {
  const std::string state_path = run_dir + "/checkpoint/state.json";
  const std::string agent_path = run_dir + "/checkpoint/agent.pt";
  TEVIR_THROW_UNLESS(std::filesystem::exists(state_path) && std::filesystem::exists(agent_path),
                     "'", run_dir, "' holds no tevir-rl checkpoint (checkpoint/state.json, ",
                     "checkpoint/agent.pt)");
  json state;
  try {
    state = json::parse(std::ifstream(state_path));
  } catch (const json::exception& e) {
    TEVIR_THROW_UNLESS(false, "'", state_path, "' is not JSON: ", e.what());
  }
  TEVIR_THROW_UNLESS(state.contains("identity"), "'", state_path, "' has no identity");
  const json& id = state["identity"];
  TracePolicy p;
  p.kind = TracePolicy::kActor;
  p.name = run_dir;
  try {
    sac.hidden = id.at("hidden").get<int>();
    sac.layers = id.at("layers").get<int>();
    p.progress_feature = id.at("progress_feature").get<bool>();
    const int state_dim = id.at("state_dim").get<int>() + (p.progress_feature ? 1 : 0);
    SacAgent agent(sac, state_dim, id.at("action_dim").get<int>());
    agent.Load(agent_path);
    p.actor = std::make_shared<const PolicySnapshot>(agent.Snapshot());
  } catch (const json::exception& e) {
    TEVIR_THROW_UNLESS(false, "'", state_path, "': ", e.what());
  }
  return p;
}

json TraceEpisode(Environment* env, const TracePolicy& policy, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  json steps = json::array();
  StepOutcome out = env->Reset(seed);
  steps.push_back(TraceStep(0, nullptr, out));
  bool success = out.success, lost = false;
  uint32_t m = 1;
  size_t via = 0;  // kHold: the next waypoint
  const std::vector<std::vector<double>>* replay = nullptr;
  if (policy.kind == TracePolicy::kReplay) {
    const auto it = policy.replay.find(seed);
    TEVIR_THROW_UNLESS(it != policy.replay.end(), "'", policy.name, "' has no episode of seed ",
                       seed);
    replay = &it->second;
  }
  for (int t = 1; !out.last; ++t) {
    std::vector<double> a(static_cast<size_t>(env->action_dim()));
    switch (policy.kind) {
      case TracePolicy::kExpert:
        a = CheckedExpertAction(out.expert_action, a.size(), "--policy expert");
        break;
      case TracePolicy::kRandom:
        for (double& v : a) v = uniform(rng);
        break;
      case TracePolicy::kHold:
        // A proportional move, saturated (TracePolicy::hold_gain).
        TEVIR_THROW_UNLESS(out.state.size() >= policy.hold.size() && a.size() >= policy.hold.size(),
                           "a hold policy of ", policy.hold.size(), " numbers needs as many state ",
                           "and action entries, the environment has ", out.state.size(), " and ",
                           a.size());
        while (via < policy.via.size()) {
          bool reached = true;
          for (size_t i = 0; i < policy.via[via].size(); ++i) {
            reached = reached && std::abs(policy.via[via][i] - out.state[i]) < kWaypointReached;
          }
          if (!reached) break;
          ++via;
        }
        {
          const std::vector<double>& target =
              via < policy.via.size() ? policy.via[via] : policy.hold;
          for (size_t i = 0; i < a.size(); ++i) {
            a[i] = i < target.size()
                       ? std::clamp(policy.hold_gain * (target[i] - out.state[i]), -1.0, 1.0)
                       : -1.0;
          }
        }
        break;
      case TracePolicy::kReplay:
        TEVIR_THROW_UNLESS(static_cast<size_t>(t) <= replay->size(), "'", policy.name,
                           "' ran out of actions at step ", t, " of seed ", seed);
        TEVIR_THROW_UNLESS((*replay)[t - 1].size() == a.size(), "'", policy.name, "' step ", t,
                           " has ", (*replay)[t - 1].size(), " actions, the environment ",
                           a.size());
        a = (*replay)[t - 1];
        break;
      case TracePolicy::kActor: {
        std::vector<double> s = out.state;
        if (policy.progress_feature) s.push_back(static_cast<double>(m) / policy.horizon);
        a = policy.actor->Act(s, true, rng);
        break;
      }
    }
    out = env->Step(a);
    if (out.rewarded) m = FeaturePointer(out.parts);
    steps.push_back(TraceStep(t, &a, out));
    success = success || out.success;
    if (out.lost) {
      lost = true;
      break;
    }
  }
  return {{"seed", seed},
          {"policy", policy.name},
          {"success", success},
          {"lost", lost},
          {"steps", std::move(steps)}};
}

}  // namespace tevir::rl
