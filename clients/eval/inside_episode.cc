#include "clients/eval/inside_episode.h"

#include "clients/eval/robustness.h"
#include "reward_server/core/episode_metrics.h"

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
  std::vector<std::array<double, 3>> hand;
  for (int t = 0; t <= success_step; ++t) hand.push_back(record.steps[static_cast<size_t>(t)].hand);
  // The plan as the server published it: decoded frames, encoded again (frame 0 included,
  // though only h >= 1 are samples).
  const PlanImages plan = PlanFrames(record.plan);
  const std::vector<MultiViewLatent> plan_latents =
      plan.empty() ? std::vector<MultiViewLatent>{} : EncodeFrames(encoder, plan);
  const ViewRange range = AddExpertEpisode(EncodeFrames(encoder, frames), hand, success_step,
                                           plan_latents, held_out, group, probe);
  summary->range_first_to_success = range.first_to_success;
  summary->range_neighbours = range.neighbours;
}

}  // namespace tevir::eval
