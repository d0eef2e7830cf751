#pragma once

// The bookkeeping every torch model of tevir repeats: its parameter count and its optimizer's
// state on disk. Includes torch: never include this from a header.

#include <torch/torch.h>

#include <cstdint>
#include <string>

namespace tevir::torch_util {

/// The number of scalars in the module's parameters.
int64_t ParameterCount(const torch::nn::Module& module);

/// Writes the optimizer's state (moments, step counts) to `path`.
void SaveOptimizer(const torch::optim::Optimizer& optimizer, const std::string& path);

/// Reads the optimizer's state from `path`; throws InvalidArgument, naming the file, when it
/// cannot be read or does not fit the optimizer's parameters.
void LoadOptimizer(torch::optim::Optimizer& optimizer, const std::string& path);

}  // namespace tevir::torch_util
