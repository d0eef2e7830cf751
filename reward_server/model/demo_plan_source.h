#pragma once

#include <map>
#include <string>
#include <vector>

#include "reward_server/model/demonstration.h"
#include "reward_server/model/image_encoder.h"
#include "reward_server/model/plan_source.h"

namespace tevir {

/// The "reference demo" plan source: the plan is H key frames taken uniformly from a recorded
/// demonstration (frame 0 to its success step, or to its last frame), encoded by the active
/// encoder. Frame 0 is replaced by the episode's own first observation, so ẑ_0 is always that.
/// Demonstrations are loaded and encoded once, at construction; MakePlan only copies.
class DemoPlanSource final : public PlanSource {
 public:
  /// `demos` maps task names to demonstration folders; the entry "" (if present) serves any
  /// other task. Every folder is loaded for `views` and must match the encoder's input size.
  /// Throws InvalidArgument if a folder cannot be loaded.
  DemoPlanSource(const std::map<std::string, std::string>& demos,
                 const std::vector<std::string>& views, int horizon, const ImageEncoder& encoder);

  int horizon() const override { return horizon_; }
  PlanFrames MakePlan(const PlanRequest& request) const override;

 private:
  int horizon_;
  std::string encoder_id_;
  std::map<std::string, PlanFrames> plans_;  // task name -> encoded key frames
};

}  // namespace tevir
