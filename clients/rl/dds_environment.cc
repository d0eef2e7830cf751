#include "clients/rl/dds_environment.h"

#include <algorithm>
#include <future>
#include <thread>

#include <spdlog/spdlog.h>

#include "idl/qos.h"

namespace tevir::rl {
namespace {

using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

}  // namespace

DdsPeers::DdsPeers(const dds::Participant& p, const std::string& prefix)
    : participant(p), rewards(p, "tevir-rl", 0, {prefix + "/*"}) {
  if (!p.source_partitions()) {
    resend = std::make_unique<dds::Writer<msg::Observation>>(p, dds::kObservationTopic,
                                                             dds::QosProfile::kObservation);
  }
}

bool DdsPeers::ServerAlive() const { return rewards.LatestServerStatus().has_value(); }

DdsEnvironment::DdsEnvironment(DdsPeers& peers, std::string source, DdsEnvironmentOptions options)
    : peers_(peers), options_(std::move(options)), sim_(peers.participant, std::move(source)) {
  if (peers.participant.source_partitions()) {
    own_resend_ = std::make_unique<dds::Writer<msg::Observation>>(
        peers.participant, dds::kObservationTopic, dds::QosProfile::kObservation,
        peers.participant.PartitionsOf(sim_.source()));
  }
}

StepOutcome DdsEnvironment::Reset(uint64_t seed) {
  const Clock::time_point deadline = Clock::now() + server_wait_;
  while (!peers_.ServerAlive()) {
    if (Clock::now() > deadline) {
      throw clients::TimeoutError("no tevir-server heartbeat for " +
                                  std::to_string(server_wait_.count() / 1000) +
                                  " s: is the reward server running on this domain and tag?");
    }
    std::this_thread::sleep_for(milliseconds(100));
  }
  clients::SimResetSpec spec;
  spec.task_name = options_.task_name;
  spec.seed = seed;
  spec.max_steps = options_.max_steps;
  spec.text = options_.text;
  spec.overrides = options_.overrides;
  const Clock::time_point start = Clock::now();
  const msg::Observation obs = sim_.Reset(spec, options_.sim_timeout);
  sim_s_ += Seconds(start);
  // Step 0 has no transition into it: its Reward (which waits for the plan) is not awaited.
  return Outcome(obs, false);
}

StepOutcome DdsEnvironment::Step(const std::vector<double>& action) {
  const Clock::time_point start = Clock::now();
  const msg::Observation obs = sim_.Step(action, options_.sim_timeout);
  sim_s_ += Seconds(start);
  return Outcome(obs, true);
}

StepOutcome DdsEnvironment::Outcome(const msg::Observation& obs, bool score) {
  StepOutcome out;
  out.state = obs.state;
  out.expert_action = obs.expert_action;
  out.last = obs.last;
  out.success = obs.has_sparse && obs.sparse_reward > 0.5;
  if (!score) return out;
  const Clock::time_point start = Clock::now();
  std::future<msg::Reward> reward =
      peers_.rewards.Expect(obs.source, obs.episode, obs.step, options_.reward_timeout);
  milliseconds backoff = options_.busy_backoff;
  for (;;) {
    // Wait in slices, so a server that died is noticed by its missing heartbeat within about
    // 3 s instead of the whole reward_timeout.
    while (reward.wait_for(milliseconds(200)) != std::future_status::ready) {
      if (!peers_.ServerAlive()) {
        out.status = msg::Status::kInternal;
        out.lost = true;
        reward_s_ += Seconds(start);
        return out;
      }
    }
    try {
      out.parts = PartsOf(reward.get(), obs);
      out.rewarded = true;
      break;
    } catch (const clients::StatusError& e) {
      if (e.status() == msg::Status::kBusy && out.busy_retries < options_.busy_retries) {
        // The server took nothing of it: send the same observation again, after a pause.
        ++out.busy_retries;
        std::this_thread::sleep_for(backoff);
        backoff = std::min(backoff * 2, milliseconds(500));
        reward = peers_.rewards.Expect(obs.source, obs.episode, obs.step, options_.reward_timeout);
        try {
          (own_resend_ ? *own_resend_ : *peers_.resend).Write(obs);
        } catch (const std::exception& w) {
          spdlog::warn("{} step {}: resending after BUSY failed: {}", obs.source, obs.step,
                       w.what());
        }
        continue;
      }
      out.status = e.status();
      break;
    } catch (const clients::TimeoutError&) {
      out.status = msg::Status::kInternal;
      out.lost = !peers_.ServerAlive();
      break;
    }
  }
  reward_s_ += Seconds(start);
  return out;
}

}  // namespace tevir::rl
