#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "idl/messages.h"
#include "reward_server/model/rgb_image.h"

namespace tevir {

/// An Observation carrying `images` as raw RGB8 views named `names` (index-aligned), stamped
/// with the current system time. Throws InvalidArgument if the counts differ.
msg::Observation MakeObservation(const std::string& source, uint64_t episode, uint32_t step,
                                 const std::vector<std::string>& names,
                                 const std::vector<RgbImage>& images);

}  // namespace tevir
