#pragma once

#include "reward_server/service/server_config.h"
#include "reward_server/service/server_node.h"

namespace tevir {

/// The encoder and plan source `config` asks for, the learned ones included: encoder "vq" and
/// plan source "diffusion" load config.bundle (docs/model.md) and check that its image size,
/// views and horizon match the config. Throws InvalidArgument saying what does not fit.
/// (Lives in its own library because it links libtorch.)
ServerModels MakeServerModels(const ServerConfig& config);

/// For a process that runs libtorch models on several threads of its own (tevir-server's
/// workers, tevir-eval beside the server it starts): unless OMP_NUM_THREADS is set, sets it to
/// 1 and re-executes the program with `argv`, since OpenMP reads it only when it loads.
/// libtorch's pool defaults to one thread per core in every calling thread, and the nested
/// pools only contend (tevir-server bench, 8 workers: 355 steps/s with the default, 1008 with
/// one thread; docs/BENCHMARKS.md). Returns (and the default stays) only if the exec fails.
/// Call it first thing in main.
void UseOneOpenMpThread(char** argv);

}  // namespace tevir
