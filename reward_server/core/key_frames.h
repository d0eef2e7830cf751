#pragma once

#include <vector>

namespace tevir {

/// Indices of H key frames taken uniformly from frame 0 to frame `last` inclusive:
/// k_h = round(h * last / (H - 1)) for H > 1, and {0} for H = 1. Indices may repeat when
/// last < H - 1. Throws InvalidArgument if horizon < 1 or last < 0.
std::vector<int> KeyFrameIndices(int last, int horizon);

}  // namespace tevir
