#include "reward_server/model/rgb_image.h"

#include <gtest/gtest.h>

#include "base/check.h"

namespace tevir {
namespace {

// PNG encoding round-trips exactly and keeps RGB channel order.
TEST(RgbImageTest, PngRoundTripKeepsChannelOrder) {
  RgbImage im(4, 2);
  im.pixels[0] = 255;          // pixel (0,0) pure red
  im.pixels[3 * 5 + 2] = 200;  // pixel (1,1) blue
  const RgbImage back = DecodeCompressed(EncodePng(im));
  EXPECT_EQ(back.width, 4);
  EXPECT_EQ(back.height, 2);
  EXPECT_EQ(back.pixels, im.pixels);
}

// Garbage bytes are not an image.
TEST(RgbImageTest, GarbageIsRejected) {
  EXPECT_THROW(DecodeCompressed({1, 2, 3, 4}), InvalidArgument);
  EXPECT_THROW(DecodeCompressed({}), InvalidArgument);
}

// Downscaling averages areas.
TEST(RgbImageTest, ResizeAverages) {
  RgbImage im(2, 2);
  for (size_t i = 0; i < im.pixels.size(); i += 3) im.pixels[i] = (i == 0) ? 200 : 0;
  const RgbImage small = Resize(im, 1, 1);
  EXPECT_EQ(small.pixels[0], 50);
}

}  // namespace
}  // namespace tevir
