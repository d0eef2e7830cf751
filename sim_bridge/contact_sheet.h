#pragma once

#include <string>
#include <vector>

#include "reward_server/model/rgb_image.h"

namespace tevir::sim {

/// Renders every task's three views at reset and at the expert's first success (seed `seed`)
/// into one PNG: a row per task, labelled, views scaled by `scale`. Returns the image and
/// writes it to `path` if not empty. Throws if a task's expert does not succeed.
RgbImage MakeContactSheet(const std::vector<std::string>& tasks, uint64_t seed, int image_size,
                          int scale, const std::string& path);

}  // namespace tevir::sim
