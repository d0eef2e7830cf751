#pragma once

// Conversions between tevir's images and latents and libtorch tensors, shared by the torch
// models' .cc files. Includes torch: never include this from a header.

#include <torch/torch.h>

#include <vector>

#include <Eigen/Core>

#include "reward_server/model/rgb_image.h"

namespace tevir::torch_images {

/// N×H×W×3 uint8 images → N×3×H×W floats in [0, 1]; throws InvalidArgument for an image that
/// is not size × size RGB.
torch::Tensor ToTensor(const std::vector<const RgbImage*>& images, int size);

/// Latent grids N×D×g×g → cell-major rows N×(g·g·D) (cell (y, x), then channel).
torch::Tensor ToFlat(const torch::Tensor& z);

/// N×L rows → one Eigen vector each.
std::vector<Eigen::VectorXf> ToVectors(const torch::Tensor& flat);

}  // namespace tevir::torch_images
