#pragma once

// RgbImage and OpenCV, for the code that already uses OpenCV (the OpenCV-free interface is
// rgb_image.h).

#include <opencv2/core.hpp>

#include "reward_server/model/rgb_image.h"

namespace tevir {

/// A CV_8UC3 header over `image`'s RGB pixels: no copy, valid while `image` lives unchanged.
cv::Mat RgbMatView(const RgbImage& image);
/// A copy of a CV_8UC3 RGB Mat (any row step).
RgbImage RgbFromMat(const cv::Mat& rgb);
/// A copy of a CV_8UC3 BGR Mat (OpenCV's order), converted to RGB.
RgbImage FromBgr(const cv::Mat& bgr);
/// `image` as a new CV_8UC3 BGR Mat. Throws InvalidArgument if its buffer is not w x h x 3.
cv::Mat ToBgr(const RgbImage& image);

}  // namespace tevir
