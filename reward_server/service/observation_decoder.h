#pragma once

#include <stdexcept>
#include <string>
#include <vector>

#include "idl/messages.h"
#include "reward_server/model/rgb_image.h"

namespace tevir {

/// An observation the server cannot use; status() is what the Reward answers with.
class ObservationError : public std::runtime_error {
 public:
  ObservationError(msg::Status status, const std::string& message)
      : std::runtime_error(message), status_(status) {}
  msg::Status status() const { return status_; }

 private:
  msg::Status status_;
};

/// Limits an observation must respect.
struct ObservationLimits {
  int width = 64;  ///< every view, after decoding, in pixels
  int height = 64;
  size_t max_image_bytes = 1 << 20;  ///< encoded bytes per view
};

/// Decodes one view and checks its size against `limits`; throws ObservationError with
/// kTooLarge or kBadImage as DecodeObservation does.
RgbImage DecodeView(const msg::Image& view, const ObservationLimits& limits);

/// Checks an observation's numbers and decodes the views named in `views`, in that order.
/// Extra views are ignored. Throws ObservationError with:
/// kMissingView (absent or duplicated view), kTooLarge (bytes over the limit), kBadImage
/// (wrong size, undecodable, unknown encoding), kBadValue (NaN/Inf sparse reward or state).
std::vector<RgbImage> DecodeObservation(const msg::Observation& obs,
                                        const std::vector<std::string>& views,
                                        const ObservationLimits& limits);

}  // namespace tevir
