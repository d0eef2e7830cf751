// Fuzz target: the JSON trajectory of `tevir-server score` (docs/reward.md).

#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "base/check.h"
#include "reward_server/service/score.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const nlohmann::json input = nlohmann::json::parse(data, data + size, nullptr, false);
  if (input.is_discarded()) return 0;
  try {
    tevir::ScoreTrajectory(input);
  } catch (const tevir::InvalidArgument&) {
  }
  return 0;
}
