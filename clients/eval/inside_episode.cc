#include "clients/eval/inside_episode.h"

#include "clients/eval/robustness.h"
#include "reward_server/core/key_frames.h"

namespace tevir::eval {

void MeasureLatents(const ImageEncoder& encoder, const EpisodeRecord& record, bool held_out,
                    uint64_t group, EpisodeSummary* summary, HandProbeSet* probe) {
  if (!record.error.empty() || !record.success || record.frames.empty()) return;
  // The first success, and the hand at each step (steps arrive in order from step 0).
  int success_step = -1;
  for (const StepRecord& s : record.steps) {
    if (!s.has_hand) return;
    if (success_step < 0 && s.success) success_step = static_cast<int>(s.step);
  }
  if (success_step < 1 || static_cast<size_t>(success_step) >= record.frames.size() ||
      record.steps.size() < record.frames.size()) {
    return;
  }
  const std::vector<std::vector<RgbImage>> frames(record.frames.begin(),
                                                  record.frames.begin() + success_step + 1);
  const std::vector<MultiViewLatent> latents = EncodeFrames(encoder, frames);
  const ViewRange range = MeasureViewRange(latents, success_step);
  summary->range_first_to_success = range.first_to_success;
  summary->range_neighbours = range.neighbours;
  for (int t = 0; t <= success_step; t += 2) {
    probe->AddReal(latents[static_cast<size_t>(t)], record.steps[static_cast<size_t>(t)].hand,
                   held_out, group);
  }
  const PlanImages plan = PlanFrames(record.plan);
  if (plan.empty()) return;
  const std::vector<int> key = KeyFrameIndices(success_step, static_cast<int>(plan.size()));
  const std::vector<std::vector<RgbImage>> generated(plan.begin() + 1, plan.end());
  const std::vector<MultiViewLatent> plan_latents = EncodeFrames(encoder, generated);
  for (size_t h = 1; h < plan.size(); ++h) {
    probe->AddPlan(plan_latents[h - 1], record.steps[static_cast<size_t>(key[h])].hand);
  }
}

}  // namespace tevir::eval
