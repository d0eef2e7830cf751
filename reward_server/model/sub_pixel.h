#pragma once

// libtorch helpers for the models' .cc files and their tests only (torch headers stay out of
// everything else).

#include <torch/torch.h>

namespace tevir {

/// The transposed convolution of a 4×4 kernel with stride 2 and padding 1 (the autoencoder's
/// upsampling), computed as one 3×3 convolution into the four output phases followed by a
/// pixel shuffle. Same result as torch::conv_transpose2d(x, weight, bias, 2, 1) up to
/// floating-point rounding, at a fraction of its CPU time: libtorch's CPU transposed
/// convolution reaches about 7 GFLOP/s here, a plain convolution the GEMM rate.
/// x: N×C_in×H×W, weight: C_in×C_out×4×4 (ConvTranspose2d's layout), bias: C_out or undefined.
torch::Tensor TransposedConvBySubPixel(const torch::Tensor& x, const torch::Tensor& weight,
                                       const torch::Tensor& bias);

}  // namespace tevir
