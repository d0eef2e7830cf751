#include "reward_server/model/demo_plan_source.h"

#include "base/check.h"
#include "reward_server/core/key_frames.h"

namespace tevir {

DemoPlanSource::DemoPlanSource(const std::map<std::string, std::string>& demos,
                               const std::vector<std::string>& views, int horizon,
                               const ImageEncoder& encoder)
    : horizon_(horizon), encoder_id_(encoder.id()) {
  TEVIR_THROW_UNLESS(horizon >= 1, "plan horizon must be >= 1, got ", horizon);
  TEVIR_THROW_UNLESS(!demos.empty(), "the demo plan source needs at least one demonstration");
  for (const auto& [task, dir] : demos) {
    const Demonstration demo = LoadDemonstration(dir, views);
    PlanFrames plan;
    plan.model_id = "demo:" + encoder_id_;
    for (const int k : KeyFrameIndices(demo.last_useful_step(), horizon)) {
      std::vector<const RgbImage*> frame;
      for (const RgbImage& image : demo.frames[k]) {
        TEVIR_THROW_UNLESS(
            image.width == encoder.input_width() && image.height == encoder.input_height(),
            "demonstration '", dir, "' has ", image.width, "x", image.height,
            " frames, the encoder takes ", encoder.input_width(), "x", encoder.input_height());
        frame.push_back(&image);
      }
      plan.latents.push_back(encoder.EncodeViews(frame));
      plan.images.push_back(demo.frames[k]);
    }
    plans_.emplace(task, std::move(plan));
  }
}

PlanFrames DemoPlanSource::MakePlan(const PlanRequest& request) const {
  auto it = plans_.find(request.task_name);
  if (it == plans_.end()) it = plans_.find("");
  TEVIR_THROW_UNLESS(it != plans_.end(), "no demonstration configured for task '",
                     request.task_name, "' and no default demonstration");
  PlanFrames plan = it->second;
  // ẑ_0 is the episode's own first observation.
  if (request.first_latent != nullptr) plan.latents[0] = *request.first_latent;
  if (request.first_images != nullptr) plan.images[0] = *request.first_images;
  return plan;
}

}  // namespace tevir
