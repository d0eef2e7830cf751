#pragma once

#include "clients/eval/episode.h"
#include "clients/eval/report.h"
#include "reward_server/core/episode_metrics.h"
#include "reward_server/model/image_encoder.h"

namespace tevir::eval {

/// Measures what needs the latents of an expert episode (docs/reward-quality.md, "Inside an
/// episode"): the similarity range per view into `summary`, and the hand probe's samples into
/// `probe`: every second real frame up to the success (for fitting, or held out), and each
/// generated plan frame h = 1..H−1 with the expert's hand at its key frame step
/// KeyFrameIndices(T, H)[h]. Does nothing for an episode that failed, had an error, kept no
/// frames or carried no state; a plan without frames adds no plan samples. `group` names the
/// episode for the probe's ridge choice.
void MeasureLatents(const ImageEncoder& encoder, const EpisodeRecord& record, bool held_out,
                    uint64_t group, EpisodeSummary* summary, HandProbeSet* probe);

}  // namespace tevir::eval
