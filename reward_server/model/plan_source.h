#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "reward_server/core/multi_view.h"
#include "reward_server/model/rgb_image.h"

namespace tevir {

/// What a plan is asked for: the episode's task and its first observation.
struct PlanRequest {
  std::string task_name;
  std::string text;
  uint64_t seed = 0;
  const std::vector<RgbImage>* first_images = nullptr;  ///< one per view, in view order
  const MultiViewLatent* first_latent = nullptr;        ///< their encodings
  /// false: the latents only (what the reward needs); a source whose images cost extra work
  /// may then leave PlanFrames::images empty, for AddImages to fill later.
  bool with_images = true;
};

/// H key frames: latents for the reward and images for people to look at.
struct PlanFrames {
  std::vector<MultiViewLatent> latents;       ///< latents[h][v]
  std::vector<std::vector<RgbImage>> images;  ///< images[h][v], RGB
  std::string model_id;                       ///< what made the plan
};

/// Produces the plan ẑ_0..ẑ_{H-1} of an episode. ẑ_0 is always the episode's first
/// observation (DESIGN.md §2). Implementations must be safe to call from several threads.
class PlanSource {
 public:
  virtual ~PlanSource() = default;
  /// H, the number of plan frames it returns.
  virtual int horizon() const = 0;
  /// Builds the plan; throws InvalidArgument when the request cannot be served (e.g. no
  /// demonstration for the task).
  virtual PlanFrames MakePlan(const PlanRequest& request) const = 0;
  /// The plans of several requests, in request order; the same plans as MakePlan of each.
  /// A source that can batch (the diffusion model) makes them together, which costs less
  /// than one at a time. Throws if any request cannot be served; the caller then asks for
  /// them one at a time to tell which.
  virtual std::vector<PlanFrames> MakePlans(const std::vector<PlanRequest>& requests) const {
    std::vector<PlanFrames> plans;
    plans.reserve(requests.size());
    for (const PlanRequest& r : requests) plans.push_back(MakePlan(r));
    return plans;
  }
  /// Fills plan->images when MakePlan left them empty (request.with_images false). The
  /// default does nothing: its plans always come with their images.
  virtual void AddImages(const PlanRequest& request, PlanFrames* plan) const {
    (void)request;
    (void)plan;
  }
};

}  // namespace tevir
