#include "reward_server/model/compute_rate.h"

#include <torch/torch.h>

#include <chrono>

namespace tevir {

double MatrixProductGflops(int64_t m, int64_t k, int64_t n) {
  using Clock = std::chrono::steady_clock;
  torch::NoGradGuard no_grad;
  const auto a = torch::randn({m, k});
  const auto b = torch::randn({k, n});
  auto c = torch::mm(a, b);  // warm-up
  int reps = 0;
  const auto t0 = Clock::now();
  double s = 0;
  while (reps < 3 || s < 0.5) {
    c = torch::mm(a, b);
    ++reps;
    s = std::chrono::duration<double>(Clock::now() - t0).count();
  }
  return 2.0 * static_cast<double>(m * k * n) * reps / (s * 1e9);
}

int TorchThreads() { return torch::get_num_threads(); }

}  // namespace tevir
