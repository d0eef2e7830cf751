#pragma once

#include <string>
#include <vector>

#include "clients/rl/rl_config.h"
#include "clients/rl/trainer.h"

namespace tevir::rl {

/// Writes OUT/curves.png (success rate, TeViR and shaped returns of the evaluations against
/// env steps) and OUT/report.md (the run's settings, its evaluation table, where time went).
/// The agent learns from Observation.state; only its reward comes from the images.
void WriteRunReport(const std::string& out_dir, const RlConfig& config,
                    const std::vector<EvalRow>& rows);

}  // namespace tevir::rl
