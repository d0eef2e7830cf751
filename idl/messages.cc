#include "idl/messages.h"

#include <chrono>

namespace tevir::msg {

const char* StatusName(Status status) {
  switch (status) {
    case Status::kOk:
      return "OK";
    case Status::kBadImage:
      return "BAD_IMAGE";
    case Status::kMissingView:
      return "MISSING_VIEW";
    case Status::kStepOutOfOrder:
      return "STEP_OUT_OF_ORDER";
    case Status::kUnknownEpisode:
      return "UNKNOWN_EPISODE";
    case Status::kEpisodeEnded:
      return "EPISODE_ENDED";
    case Status::kBadValue:
      return "BAD_VALUE";
    case Status::kTooLarge:
      return "TOO_LARGE";
    case Status::kBusy:
      return "BUSY";
    case Status::kPlanFailed:
      return "PLAN_FAILED";
    case Status::kInternal:
      return "INTERNAL";
  }
  return "UNKNOWN_STATUS";
}

const char* EncodingName(Encoding encoding) {
  switch (encoding) {
    case Encoding::kRgb8:
      return "rgb8";
    case Encoding::kPng:
      return "png";
    case Encoding::kJpeg:
      return "jpeg";
  }
  return "unknown";
}

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

int64_t SteadyNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace tevir::msg
