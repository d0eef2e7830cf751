#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "clients/reward_client.h"
#include "clients/sim_client.h"
#include "idl/messages.h"
#include "reward_server/model/rgb_image.h"
#include "reward_server/service/observation_decoder.h"

namespace tevir::eval {

/// The four behaviours tevir-eval runs in the sim (docs/reward-quality.md).
enum class Behaviour {
  kExpert,      ///< the task's scripted expert, with the task's own instruction
  kNoisy,       ///< the expert's action plus N(0, σ²) per component, clipped to [-1, 1]
  kRandom,      ///< uniform [-1, 1]⁴ actions
  kMismatched,  ///< the scripted expert, while the server is given another task's instruction
};

const char* BehaviourName(Behaviour b);
/// Throws InvalidArgument for a name other than expert, noisy, random, mismatched.
Behaviour ParseBehaviour(const std::string& name);
std::vector<Behaviour> AllBehaviours();

/// The task whose instruction the mismatched behaviour gives the server for `task`: the
/// opposite where there is one (drawer-open → drawer-close), else a task on another object.
std::string MismatchedTask(const std::string& task);

/// One step as the evaluation saw it: the server's reward and the sim's success test.
struct StepRecord {
  uint32_t step = 0;
  double total = 0.0;
  double dist = 0.0;
  double prog = 0.0;
  double expl = 0.0;
  uint32_t m = 0;
  uint32_t h_star = 0;
  bool success = false;          ///< the sim's success test at this step
  std::array<double, 3> hand{};  ///< the hand's position (Observation.state[0..2]), m
  bool has_hand = false;         ///< false when the observation carried no state
};

/// One finished episode.
struct EpisodeRecord {
  std::string task;
  uint64_t seed = 0;
  Behaviour behaviour = Behaviour::kExpert;
  std::string text;  ///< the instruction the server was given
  std::vector<StepRecord> steps;
  bool success = false;  ///< the success test held at some step (Meta-World's success)
  double ret = 0.0;      ///< sum of the rewards
  std::string error;     ///< non-empty when a reward could not be had (the episode is left out)
  msg::Plan plan;        ///< the server's plan (decoded key frames), if it arrived
  /// Every observation's views (index: step), kept when the request asks for them.
  std::vector<std::vector<RgbImage>> frames;
  std::vector<double> sparse;  ///< the Observation's sparse reward per step
};

struct EpisodeRequest {
  std::string task;
  /// The views to keep, in the order of the server's `views` config (and of its Plan).
  std::vector<std::string> views = {"left", "top", "close"};
  /// The server's image size and byte limit, to decode the kept frames as the server does.
  ObservationLimits limits;
  uint64_t seed = 0;
  Behaviour behaviour = Behaviour::kExpert;
  std::string text;          ///< the instruction for the server ("" for the task's own)
  double noise_sigma = 1.0;  ///< σ of kNoisy
  uint32_t max_steps = 0;    ///< 0: the bridge's default
  bool keep_frames = false;
  std::chrono::milliseconds timeout{30000};
  /// Steps sent ahead of the rewards that have arrived (the server parks observations
  /// while it makes the plan, up to its max_pending_per_episode).
  int window = 32;
};

/// Called in step order as each reward arrives.
using StepCallback = std::function<void(const EpisodeRecord&, const StepRecord&)>;

/// Runs one episode in the sim through `sim` and collects the rewards the server answers for
/// its observations through `rewards`. A status error or a timeout of a reward ends the
/// episode with `error` set; a sim error throws.
EpisodeRecord RunEpisode(clients::SimClient& sim, clients::RewardClient& rewards,
                         const EpisodeRequest& request, const StepCallback& on_step = {});

/// The action a behaviour takes on `obs` (kMismatched acts as the expert).
std::vector<double> ActionFor(Behaviour b, const msg::Observation& obs, double noise_sigma,
                              uint64_t* rng_state);

}  // namespace tevir::eval
