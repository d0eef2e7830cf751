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
};

}  // namespace tevir
