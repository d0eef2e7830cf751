#include "reward_server/service/score.h"

#include <cmath>
#include <string>

#include "base/check.h"
#include "reward_server/core/episode_reward.h"

namespace tevir {
namespace {

using nlohmann::json;

double Number(const json& j, const std::string& where) {
  TEVIR_THROW_UNLESS(j.is_number(), where, " must be a number, got ", j.dump());
  const double v = j.get<double>();
  TEVIR_THROW_UNLESS(std::isfinite(v), where, " must be finite");
  return v;
}

// Reads one frame's views, in `views` order, checking presence, sizes and non-zero norm.
MultiViewLatent ReadFrame(const json& frame, const std::vector<std::string>& views,
                          std::vector<Eigen::Index>* sizes, const std::string& where) {
  TEVIR_THROW_UNLESS(frame.is_object(), where, " must be an object of view vectors");
  MultiViewLatent out;
  for (size_t v = 0; v < views.size(); ++v) {
    const std::string at = where + "." + views[v];
    TEVIR_THROW_UNLESS(frame.contains(views[v]), where, " has no view '", views[v], "'");
    const json& vec = frame.at(views[v]);
    TEVIR_THROW_UNLESS(vec.is_array() && !vec.empty(), at, " must be a non-empty array of numbers");
    Eigen::VectorXf z(static_cast<Eigen::Index>(vec.size()));
    double norm2 = 0.0;
    for (size_t i = 0; i < vec.size(); ++i) {
      const double x = Number(vec[i], at + "[" + std::to_string(i) + "]");
      z[static_cast<Eigen::Index>(i)] = static_cast<float>(x);
      norm2 += x * x;
    }
    if ((*sizes)[v] < 0) (*sizes)[v] = z.size();
    TEVIR_THROW_UNLESS(z.size() == (*sizes)[v], at, " has ", z.size(),
                       " elements, earlier frames have ", (*sizes)[v], " (ragged vectors)");
    TEVIR_THROW_UNLESS(norm2 > 0.0, at, ": zero vector (cosine similarity is undefined)");
    out.push_back(std::move(z));
  }
  return out;
}

}  // namespace

json ScoreTrajectory(const json& input) {
  TEVIR_THROW_UNLESS(input.is_object(),
                     "input must be a JSON object with params, plan, trajectory");
  for (const char* key : {"plan", "trajectory"}) {
    TEVIR_THROW_UNLESS(input.contains(key) && input[key].is_array(), "input needs an array '", key,
                       "'");
  }
  const json& plan_j = input["plan"];
  const json& traj_j = input["trajectory"];
  TEVIR_THROW_UNLESS(!plan_j.empty(), "plan must have H >= 1 frames, got 0");

  // Parameters and views.
  RewardParams params;
  ViewSet views;
  const json params_j = input.value("params", json::object());
  TEVIR_THROW_UNLESS(params_j.is_object(), "params must be an object");
  if (params_j.contains("theta")) params.theta = Number(params_j["theta"], "params.theta");
  if (params_j.contains("theta_frames")) {
    const json& f = params_j["theta_frames"];
    TEVIR_THROW_UNLESS(f.is_array(), "params.theta_frames must be an array of H numbers");
    for (size_t h = 0; h < f.size(); ++h)
      params.theta_frames.push_back(Number(f[h], "params.theta_frames[" + std::to_string(h) + "]"));
  }
  if (params_j.contains("alpha")) params.alpha = Number(params_j["alpha"], "params.alpha");
  if (params_j.contains("success_theta")) {
    params.success_theta = Number(params_j["success_theta"], "params.success_theta");
  }
  // The boolean switches, each optional; a value of another type is refused with its key.
  const auto read_bool = [&params_j](const char* key, bool* out) {
    if (!params_j.contains(key)) return;
    TEVIR_THROW_UNLESS(params_j[key].is_boolean(), "params.", key, " must be a boolean");
    *out = params_j[key].get<bool>();
  };
  read_bool("use_sparse", &params.use_sparse);
  read_bool("centred", &params.centred);
  read_bool("unlock_ahead", &params.unlock_ahead);
  read_bool("progress_between", &params.progress_between);
  // The named choices, each optional: a string parsed by `parse`, anything else refused.
  const auto read_choice = [&params_j](const char* key, const char* names, auto parse,
                                       auto* value) {
    if (!params_j.contains(key)) return;
    const json& b = params_j[key];
    TEVIR_THROW_UNLESS(b.is_string(), "params.", key, " must be ", names);
    *value = parse(b.get<std::string>(), std::string("params.") + key);
  };
  read_choice("between_from", "\"plan\" or \"reached\"", ParseBetweenFrom, &params.between_from);
  read_choice("progress_from", "\"argmax\" or \"pointer\"", ParseProgressFrom,
              &params.progress_from);
  read_choice("dist_to", "\"argmax\" or \"farthest\"", ParseDistTo, &params.dist_to);
  if (params_j.contains("weights")) {
    const json& w = params_j["weights"];
    TEVIR_THROW_UNLESS(w.is_object() && !w.empty(),
                       "params.weights must map view names to numbers");
    for (const auto& [name, value] : w.items()) {
      views.names.push_back(name);
      views.weights.push_back(Number(value, "params.weights." + name));
    }
  } else {
    TEVIR_THROW_UNLESS(plan_j[0].is_object() && !plan_j[0].empty(),
                       "plan[0] must be an object of view vectors");
    for (const auto& [name, value] : plan_j[0].items()) {
      views.names.push_back(name);
      views.weights.push_back(1.0);
    }
  }
  views.Validate();
  params.Validate();

  std::vector<Eigen::Index> sizes(views.names.size(), -1);
  std::vector<MultiViewLatent> plan;
  for (size_t h = 0; h < plan_j.size(); ++h) {
    plan.push_back(ReadFrame(plan_j[h], views.names, &sizes, "plan[" + std::to_string(h) + "]"));
  }
  EpisodeReward reward(std::move(plan), views, params);

  json out = json::array();
  for (size_t t = 0; t < traj_j.size(); ++t) {
    const std::string where = "trajectory[" + std::to_string(t) + "]";
    const MultiViewLatent z = ReadFrame(traj_j[t], views.names, &sizes, where);
    std::optional<double> sparse;
    if (traj_j[t].contains("sparse") && !traj_j[t]["sparse"].is_null()) {
      sparse = Number(traj_j[t]["sparse"], where + ".sparse");
    }
    const RewardComponents r = reward.Step(z, sparse);
    out.push_back({{"step", t},
                   {"dist", r.dist},
                   {"prog", r.prog},
                   {"expl", r.expl},
                   {"total", r.total},
                   {"h_star", r.h_star},
                   {"m", r.m}});
  }
  return out;
}

}  // namespace tevir
