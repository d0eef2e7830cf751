#pragma once

#include <cstdint>

namespace tevir {

/// GFLOP/s of libtorch's float matrix product (m×k by k×n) on the calling thread, over about
/// half a second: the compute limit the models' convolutions are measured against.
double MatrixProductGflops(int64_t m, int64_t k, int64_t n);

/// Threads libtorch's intra-op pool uses in this process.
int TorchThreads();

}  // namespace tevir
