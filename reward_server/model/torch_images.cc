#include "reward_server/model/torch_images.h"

#include <cstring>

#include "base/check.h"

namespace tevir::torch_images {

torch::Tensor ToTensor(const std::vector<const RgbImage*>& images, int size) {
  TEVIR_THROW_UNLESS(!images.empty(), "no images");
  auto t = torch::empty({static_cast<int64_t>(images.size()), size, size, 3}, torch::kUInt8);
  for (size_t i = 0; i < images.size(); ++i) {
    const RgbImage& im = *images[i];
    TEVIR_THROW_UNLESS(im.width == size && im.height == size &&
                           im.pixels.size() == static_cast<size_t>(size) * size * 3,
                       "image ", i, " is ", im.width, "x", im.height, ", the encoder takes ", size,
                       "x", size, " RGB");
    std::memcpy(t[static_cast<int64_t>(i)].data_ptr<uint8_t>(), im.pixels.data(), im.pixels.size());
  }
  return t.permute({0, 3, 1, 2}).to(torch::kFloat32).div(255.0);
}

torch::Tensor ToFlat(const torch::Tensor& z) {
  return z.permute({0, 2, 3, 1}).reshape({z.size(0), -1}).contiguous();
}

std::vector<Eigen::VectorXf> ToVectors(const torch::Tensor& flat) {
  std::vector<Eigen::VectorXf> out;
  const torch::Tensor rows = flat.contiguous();
  for (int64_t i = 0; i < rows.size(0); ++i) {
    Eigen::VectorXf v(rows.size(1));
    std::memcpy(v.data(), rows[i].data_ptr<float>(),
                sizeof(float) * static_cast<size_t>(rows.size(1)));
    out.push_back(std::move(v));
  }
  return out;
}

}  // namespace tevir::torch_images
