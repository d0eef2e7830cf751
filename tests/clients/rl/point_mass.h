#pragma once

// An in-process environment for the RL tests: a point in the unit square is moved toward a
// goal by 2-D velocity actions. Its shaped reward is minus the distance to the goal, its
// sparse reward (and success) being within 0.1 of it. It can drop rewards and lose episodes
// on chosen steps, as a failing server would. Its scripted expert heads straight for the goal.

#include <unistd.h>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "clients/rl/environment.h"

namespace tevir::rl::testing {

/// An empty-to-be folder of the test's own under the temporary directory (removed first).
inline std::filesystem::path TempDir(const std::string& name) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / (name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  return dir;
}

class PointMass final : public Environment {
 public:
  struct Faults {
    std::set<int64_t> drop_steps;  ///< env steps (counted over this instance) answered BUSY
    std::set<int64_t> lose_steps;  ///< env steps where the server is gone (episode lost)
  };
  explicit PointMass(int episode_steps, Faults faults = {},
                     std::atomic<int64_t>* stop_after = nullptr, std::atomic<bool>* stop = nullptr)
      : episode_steps_(episode_steps),
        faults_(std::move(faults)),
        stop_after_(stop_after),
        stop_(stop) {}

  int state_dim() const override { return 4; }
  int action_dim() const override { return 2; }

  StepOutcome Reset(uint64_t seed) override {
    std::mt19937_64 rng(seed * 7919 + 1);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    pos_ = {u(rng), u(rng)};
    goal_ = {u(rng), u(rng)};
    t_ = 0;
    return Outcome();
  }

  StepOutcome Step(const std::vector<double>& a) override {
    if (a == ExpertAction()) ++expert_steps_;
    for (int i = 0; i < 2; ++i) pos_[i] = std::clamp(pos_[i] + 0.15 * a[i], -1.0, 1.0);
    ++t_;
    ++steps_;
    StepOutcome out = Outcome();
    const double d = Distance();
    if (d < 0.1) ++steps_at_goal_;
    out.rewarded = true;
    out.parts.shaped = -d;
    out.parts.sparse = d < 0.1 ? 1.0 : 0.0;
    out.parts.total = 1.0 - d;  // a stand-in for the server's reward
    out.parts.dist = 1.0 - d;
    out.parts.m = 1;
    if (faults_.drop_steps.count(steps_) > 0) {
      out.rewarded = false;
      out.status = msg::Status::kBusy;
    }
    if (faults_.lose_steps.count(steps_) > 0) {
      out.rewarded = false;
      out.status = msg::Status::kInternal;
      out.lost = true;
    }
    if (stop_after_ != nullptr && stop_ != nullptr && stop_after_->fetch_sub(1) == 1) *stop_ = true;
    return out;
  }

  int64_t steps() const { return steps_; }
  /// Steps of this instance that ended within 0.1 of the goal, and steps whose action was the
  /// expert's for the state it was taken in.
  int64_t steps_at_goal() const { return steps_at_goal_; }
  int64_t expert_steps() const { return expert_steps_; }
  /// Publish no expert action from now on.
  void DropExpert() { expert_ = false; }

 private:
  std::vector<double> ExpertAction() const {
    return {std::clamp((goal_[0] - pos_[0]) / 0.15, -1.0, 1.0),
            std::clamp((goal_[1] - pos_[1]) / 0.15, -1.0, 1.0)};
  }
  double Distance() const { return std::hypot(pos_[0] - goal_[0], pos_[1] - goal_[1]); }
  StepOutcome Outcome() const {
    StepOutcome o;
    o.state = {pos_[0], pos_[1], goal_[0], goal_[1]};
    o.last = t_ >= episode_steps_;
    o.success = Distance() < 0.1;
    if (expert_) o.expert_action = ExpertAction();
    return o;
  }

  int episode_steps_;
  Faults faults_;
  std::atomic<int64_t>* stop_after_;
  std::atomic<bool>* stop_;
  std::array<double, 2> pos_{}, goal_{};
  int t_ = 0;
  int64_t steps_ = 0;
  int64_t steps_at_goal_ = 0;
  int64_t expert_steps_ = 0;
  bool expert_ = true;
};

}  // namespace tevir::rl::testing
