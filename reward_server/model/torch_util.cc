#include "reward_server/model/torch_util.h"

#include "base/check.h"

namespace tevir::torch_util {

int64_t ParameterCount(const torch::nn::Module& module) {
  int64_t n = 0;
  for (const auto& p : module.parameters()) n += p.numel();
  return n;
}

void SaveOptimizer(const torch::optim::Optimizer& optimizer, const std::string& path) {
  torch::save(optimizer, path);
}

void LoadOptimizer(torch::optim::Optimizer& optimizer, const std::string& path) {
  try {
    torch::load(optimizer, path);
  } catch (const c10::Error& e) {
    TEVIR_THROW_UNLESS(false, "cannot read optimizer state '", path,
                       "': ", e.what_without_backtrace());
  }
}

}  // namespace tevir::torch_util
