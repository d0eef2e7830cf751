#include "reward_server/service/observation_decoder.h"

#include <cmath>

#include <gtest/gtest.h>

namespace tevir {
namespace {

msg::Image Raw(const std::string& name, uint32_t w, uint32_t h) {
  msg::Image im;
  im.name = name;
  im.width = w;
  im.height = h;
  im.data.assign(static_cast<size_t>(w) * h * 3, 100);
  return im;
}

msg::Observation Good() {
  msg::Observation obs;
  obs.views = {Raw("left", 8, 8), Raw("top", 8, 8)};
  return obs;
}

msg::Status StatusOf(const msg::Observation& obs, size_t max_bytes = 1 << 20) {
  try {
    DecodeObservation(obs, {"left", "top"}, ObservationLimits{8, 8, max_bytes});
  } catch (const ObservationError& e) {
    return e.status();
  }
  return msg::Status::kOk;
}

// A well-formed observation decodes in the requested view order; extra views are ignored.
TEST(ObservationDecoderTest, DecodesInViewOrder) {
  msg::Observation obs = Good();
  std::swap(obs.views[0], obs.views[1]);
  obs.views.push_back(Raw("wrist", 4, 4));
  obs.views[0].data[0] = 7;  // top
  const auto images = DecodeObservation(obs, {"left", "top"}, ObservationLimits{8, 8, 1 << 20});
  ASSERT_EQ(images.size(), 2u);
  EXPECT_EQ(images[1].pixels[0], 7);
}

// PNG views decode too.
TEST(ObservationDecoderTest, DecodesPng) {
  msg::Observation obs = Good();
  RgbImage im(8, 8);
  im.pixels[5] = 9;
  obs.views[1].encoding = msg::Encoding::kPng;
  obs.views[1].data = EncodePng(im);
  EXPECT_EQ(DecodeObservation(obs, {"left", "top"}, ObservationLimits{8, 8, 1 << 20})[1].pixels[5],
            9);
}

// Each malformed input maps to its status.
TEST(ObservationDecoderTest, StatusPerFault) {
  EXPECT_EQ(StatusOf(Good()), msg::Status::kOk);
  msg::Observation o = Good();
  o.views.pop_back();
  EXPECT_EQ(StatusOf(o), msg::Status::kMissingView);
  o = Good();
  o.views.push_back(Raw("left", 8, 8));
  EXPECT_EQ(StatusOf(o), msg::Status::kMissingView);
  o = Good();
  o.views[0] = Raw("left", 16, 8);
  EXPECT_EQ(StatusOf(o), msg::Status::kBadImage);
  o = Good();
  o.views[0].data.pop_back();
  EXPECT_EQ(StatusOf(o), msg::Status::kBadImage);
  o = Good();
  o.views[0].encoding = msg::Encoding::kJpeg;  // raw bytes are no JPEG
  EXPECT_EQ(StatusOf(o), msg::Status::kBadImage);
  o = Good();
  o.views[0].encoding = static_cast<msg::Encoding>(42);
  EXPECT_EQ(StatusOf(o), msg::Status::kBadImage);
  EXPECT_EQ(StatusOf(Good(), 100), msg::Status::kTooLarge);
  o = Good();
  o.has_sparse = true;
  o.sparse_reward = NAN;
  EXPECT_EQ(StatusOf(o), msg::Status::kBadValue);
  o = Good();
  o.state = {0.0, INFINITY};
  EXPECT_EQ(StatusOf(o), msg::Status::kBadValue);
}

}  // namespace
}  // namespace tevir
