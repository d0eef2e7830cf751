#include "reward_server/core/key_frames.h"

#include <cmath>

#include "base/check.h"

namespace tevir {

std::vector<int> KeyFrameIndices(int last, int horizon) {
  TEVIR_THROW_UNLESS(horizon >= 1, "horizon must be >= 1, got ", horizon);
  TEVIR_THROW_UNLESS(last >= 0, "last frame index must be >= 0, got ", last);
  std::vector<int> out(horizon, 0);
  for (int h = 1; h < horizon; ++h) {
    out[h] = static_cast<int>(std::lround(static_cast<double>(h) * last / (horizon - 1)));
  }
  return out;
}

}  // namespace tevir
