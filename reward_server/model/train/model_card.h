#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace tevir {

/// Writes DIR/README.md, the bundle's model card: what it was trained on, how long each stage
/// took on which machine, the sizes, and the evaluation table (from `metrics`, the output of
/// EvaluateBundle, which took `eval_s`). `preset_option` is the tevir-train option that picks
/// the recipe ("--recipe v2"), for the reproduce command. Throws InvalidArgument if it cannot be
/// written.
void WriteModelCard(const std::string& dir, const nlohmann::json& manifest,
                    const nlohmann::json& metrics, double eval_s,
                    const std::string& preset_option);

/// "<cpu model>, N cores" of this machine (from /proc/cpuinfo).
std::string MachineDescription();

}  // namespace tevir
