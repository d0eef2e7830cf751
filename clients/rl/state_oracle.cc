#include "clients/rl/state_oracle.h"

#include <algorithm>
#include <cmath>

#include "base/check.h"
#include "sim_bridge/sim_env.h"

namespace tevir::rl {

double StateOracleOptions::theta() const { return std::exp(-reach_m / length_m); }

namespace {

// The distance between a[i..i+2] and b[i..i+2] (the hand at 0, the object at 4).
double Dist3(const std::vector<double>& a, const std::vector<double>& b, size_t i) {
  const double dx = a[i] - b[i], dy = a[i + 1] - b[i + 1], dz = a[i + 2] - b[i + 2];
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

}  // namespace

double OracleDistance(const std::vector<double>& a, const std::vector<double>& b, bool object) {
  TEVIR_THROW_UNLESS(a.size() >= 7 && b.size() >= 7,
                     "the state oracle needs states of at least 7 values (hand, gripper, object), "
                     "got ",
                     a.size(), " and ", b.size());
  return Dist3(a, b, 0) + (object ? Dist3(a, b, 4) : 0.0);
}

std::vector<std::vector<double>> ExpertKeyStates(sim::SimEnv* env, uint64_t seed, int horizon) {
  TEVIR_THROW_UNLESS(horizon >= 2, "the state oracle needs a horizon of at least 2, got ", horizon);
  env->Reset(seed);
  std::vector<std::vector<double>> path = {env->State()};
  while (!env->done()) {
    const sim::StepResult r = env->Step(env->ExpertAction());
    path.push_back(env->State());
    if (r.success) break;
  }
  const int last = static_cast<int>(path.size()) - 1;  // T: the first success, or the end
  std::vector<std::vector<double>> plan;
  for (int h = 0; h < horizon; ++h) {
    const int t = static_cast<int>(std::lround(static_cast<double>(h) * last / (horizon - 1)));
    plan.push_back(path[static_cast<size_t>(t)]);
  }
  return plan;
}

StateOracleReward::StateOracleReward(std::vector<std::vector<double>> plan,
                                     const StateOracleOptions& options)
    : plan_(std::move(plan)), options_(options), theta_(options.theta()) {
  TEVIR_THROW_UNLESS(static_cast<int>(plan_.size()) == options.horizon,
                     "the state oracle's plan has ", plan_.size(),
                     " frames, not H = ", options.horizon);
  TEVIR_THROW_UNLESS(options.skip >= 0 && options.final_fraction >= 0,
                     "the state oracle's skip and final_fraction must be >= 0 (", options.skip,
                     ", ", options.final_fraction, ")");
  final_tolerance_m_ = options.reach_m;
  if (options.final_fraction > 0) {
    TEVIR_THROW_UNLESS(plan_.front().size() >= 7 && plan_.back().size() >= 7,
                       "the state oracle's plan needs states of at least 7 values");
    final_tolerance_m_ = options.final_fraction * Dist3(plan_.back(), plan_.front(), 4);
  }
}

double StateOracleReward::Sigma(const std::vector<double>& s, int h) const {
  return std::exp(-OracleDistance(s, plan_[static_cast<size_t>(h)], options_.object) /
                  options_.length_m);
}

StateOracleReward::Step StateOracleReward::Score(const std::vector<double>& state) {
  Step out;
  out.m = m_;
  double best = -1.0;
  for (int h = 0; h < m_; ++h) {  // lowest h on ties
    const double s = Sigma(state, h);
    if (s > best) {
      best = s;
      out.h_star = h;
    }
  }
  const int last = options_.horizon - 1;
  out.dist = options_.dist_to_farthest ? Sigma(state, m_ - 1) : best;
  // Sigma above has checked the state's size.
  out.final = options_.final_object
                  ? Dist3(state, plan_[static_cast<size_t>(last)], 4) < final_tolerance_m_
                  : Sigma(state, last) > theta_;
  if (m_ < options_.horizon) {
    // The farthest frame reached among ŝ_{M−1} … ŝ_{M−1+skip} (only ŝ_{M−1} without skip).
    for (int j = std::min(m_ - 1 + options_.skip, last); j >= m_ - 1; --j) {
      if (Sigma(state, j) >= theta_) {
        m_ = std::min(j + 2, options_.horizon);
        break;
      }
    }
  }
  const int frames = options_.progress_from_pointer ? m_ - 1 : out.h_star;
  out.prog = options_.alpha * frames + (out.final ? options_.final_weight : 0.0);
  out.total = (options_.dist ? out.dist : 0.0) + out.prog;
  return out;
}

StateOracleEnvironment::StateOracleEnvironment(std::unique_ptr<Environment> inner,
                                               const std::string& task, int max_episode_steps,
                                               const StateOracleOptions& options)
    : inner_(std::move(inner)), options_(options) {
  sim::SimOptions sim_options;
  sim_options.max_steps = max_episode_steps;
  expert_env_ = std::make_unique<sim::SimEnv>(task, sim_options);
}

StateOracleEnvironment::~StateOracleEnvironment() = default;

StepOutcome StateOracleEnvironment::Reset(uint64_t seed) {
  StepOutcome out = inner_->Reset(seed);
  std::vector<std::vector<double>> plan =
      ExpertKeyStates(expert_env_.get(), seed, options_.horizon);
  // The plan is only the episode's if both simulators start from the same state.
  const std::vector<double>& s0 = plan.front();
  TEVIR_THROW_UNLESS(out.state.size() == s0.size(), "state oracle: the environment's state has ",
                     out.state.size(), " values, the in-process sim's ", s0.size());
  for (size_t i = 0; i < s0.size(); ++i) {
    TEVIR_THROW_UNLESS(std::abs(out.state[i] - s0[i]) < 1e-5, "state oracle: seed ", seed,
                       " resets the environment to another state than the in-process sim (value ",
                       i, ": ", out.state[i], " against ", s0[i], ")");
  }
  episode_ = std::make_unique<StateOracleReward>(std::move(plan), options_);
  return out;
}

StepOutcome StateOracleEnvironment::Step(const std::vector<double>& action) {
  TEVIR_THROW_UNLESS(episode_ != nullptr, "state oracle: Step before Reset");
  StepOutcome out = inner_->Step(action);
  const StateOracleReward::Step r = episode_->Score(out.state);
  out.parts.oracle = r.total;
  out.parts.oracle_m = static_cast<uint32_t>(r.m);
  out.parts.oracle_m_next = static_cast<uint32_t>(episode_->m());
  return out;
}

}  // namespace tevir::rl
