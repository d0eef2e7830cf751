#include "reward_server/service/observation_decoder.h"

#include <cmath>
#include <optional>

#include "base/check.h"

namespace tevir {
namespace {

std::string ViewNames(const msg::Observation& obs) {
  std::string out;
  for (const msg::Image& v : obs.views) out += (out.empty() ? "" : ", ") + ("'" + v.name + "'");
  return out.empty() ? "none" : out;
}

}  // namespace

RgbImage DecodeView(const msg::Image& view, const ObservationLimits& limits) {
  using msg::Status;
  if (view.data.size() > limits.max_image_bytes) {
    throw ObservationError(Status::kTooLarge,
                           internal::Concat("view '", view.name, "' has ", view.data.size(),
                                            " bytes, the limit is ", limits.max_image_bytes));
  }
  RgbImage image;
  switch (view.encoding) {
    case msg::Encoding::kRgb8: {
      // The size first: width x height x 3 of hostile values overflows 64 bits.
      if (view.width != static_cast<uint32_t>(limits.width) ||
          view.height != static_cast<uint32_t>(limits.height)) {
        throw ObservationError(
            Status::kBadImage,
            internal::Concat("view '", view.name, "' is rgb8 ", view.width, "x", view.height,
                             ", the server expects ", limits.width, "x", limits.height));
      }
      const size_t expected = static_cast<size_t>(view.width) * view.height * 3;
      if (view.data.size() != expected) {
        throw ObservationError(
            Status::kBadImage,
            internal::Concat("view '", view.name, "' is rgb8 ", view.width, "x", view.height,
                             " but has ", view.data.size(), " bytes, expected ", expected));
      }
      image.width = static_cast<int>(view.width);
      image.height = static_cast<int>(view.height);
      image.pixels = view.data;
      break;
    }
    case msg::Encoding::kPng:
    case msg::Encoding::kJpeg: {
      // The header's size before any decoding: a small file may declare a huge image (a
      // "bomb"); only the server's own size is decoded.
      const std::optional<ImageSize> size = CompressedImageSize(view.data);
      if (!size) {
        throw ObservationError(Status::kBadImage,
                               internal::Concat("view '", view.name, "': ", view.data.size(),
                                                " bytes without a PNG or JPEG header"));
      }
      if (size->width != limits.width || size->height != limits.height) {
        throw ObservationError(
            Status::kBadImage,
            internal::Concat("view '", view.name, "': its header says ", size->width, "x",
                             size->height, ", the server expects ", limits.width, "x",
                             limits.height, " (not decoded)"));
      }
      try {
        image = DecodeCompressed(view.data);
      } catch (const InvalidArgument& e) {
        throw ObservationError(Status::kBadImage,
                               internal::Concat("view '", view.name, "': ", e.what()));
      }
      break;
    }
    default:
      throw ObservationError(Status::kBadImage,
                             internal::Concat("view '", view.name, "' has unknown encoding ",
                                              static_cast<int>(view.encoding)));
  }
  if (image.width != limits.width || image.height != limits.height) {
    throw ObservationError(
        Status::kBadImage,
        internal::Concat("view '", view.name, "' is ", image.width, "x", image.height,
                         ", the server expects ", limits.width, "x", limits.height));
  }
  return image;
}

std::vector<RgbImage> DecodeObservation(const msg::Observation& obs,
                                        const std::vector<std::string>& views,
                                        const ObservationLimits& limits) {
  using msg::Status;
  if (obs.has_sparse && !std::isfinite(obs.sparse_reward)) {
    throw ObservationError(Status::kBadValue, internal::Concat("sparse_reward is not finite (",
                                                               obs.sparse_reward, ")"));
  }
  for (size_t i = 0; i < obs.state.size(); ++i) {
    if (!std::isfinite(obs.state[i])) {
      throw ObservationError(Status::kBadValue,
                             internal::Concat("state[", i, "] is not finite (", obs.state[i], ")"));
    }
  }
  std::vector<RgbImage> out;
  out.reserve(views.size());
  for (const std::string& name : views) {
    const msg::Image* found = nullptr;
    for (const msg::Image& v : obs.views) {
      if (v.name != name) continue;
      if (found != nullptr) {
        throw ObservationError(Status::kMissingView,
                               internal::Concat("view '", name, "' appears more than once"));
      }
      found = &v;
    }
    if (found == nullptr) {
      throw ObservationError(
          Status::kMissingView,
          internal::Concat("observation has no view '", name, "' (it has ", ViewNames(obs), ")"));
    }
    out.push_back(DecodeView(*found, limits));
  }
  return out;
}

}  // namespace tevir
