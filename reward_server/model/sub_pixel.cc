#include "reward_server/model/sub_pixel.h"

#include "base/check.h"

namespace tevir {

torch::Tensor TransposedConvBySubPixel(const torch::Tensor& x, const torch::Tensor& weight,
                                       const torch::Tensor& bias) {
  TEVIR_THROW_UNLESS(weight.dim() == 4 && weight.size(2) == 4 && weight.size(3) == 4,
                     "TransposedConvBySubPixel takes a 4x4 kernel");
  const int64_t in = weight.size(0), out = weight.size(1);
  // Output row 2m + a gathers input rows m + d − 1 (d = 0, 1, 2) through kernel row
  // kTap[a][d] (−1: none): y = 2·iy − 1 + ky with stride 2 and padding 1.
  constexpr int kTap[2][3] = {{3, 1, -1}, {-1, 2, 0}};
  auto k = torch::zeros({out, 2, 2, in, 3, 3}, weight.options());
  for (int a = 0; a < 2; ++a) {
    for (int b = 0; b < 2; ++b) {
      for (int dy = 0; dy < 3; ++dy) {
        for (int dx = 0; dx < 3; ++dx) {
          const int ky = kTap[a][dy], kx = kTap[b][dx];
          if (ky < 0 || kx < 0) continue;
          k.select(1, a).select(1, b).select(2, dy).select(2, dx).copy_(
              weight.select(3, kx).select(2, ky).t());
        }
      }
    }
  }
  // Channel o·4 + a·2 + b is phase (a, b) of output channel o: pixel_shuffle's order.
  const auto phases = torch::conv2d(x, k.reshape({out * 4, in, 3, 3}),
                                    bias.defined() ? bias.repeat_interleave(4) : torch::Tensor(),
                                    1, 1);
  return torch::pixel_shuffle(phases, 2);
}

}  // namespace tevir
