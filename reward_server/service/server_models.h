#pragma once

#include "reward_server/service/server_config.h"
#include "reward_server/service/server_node.h"

namespace tevir {

/// The encoder and plan source `config` asks for, the learned ones included: encoder "vq" and
/// plan source "diffusion" load config.bundle (docs/model.md) and check that its image size,
/// views and horizon match the config. Throws InvalidArgument saying what does not fit.
/// (Lives in its own library because it links libtorch.)
ServerModels MakeServerModels(const ServerConfig& config);

}  // namespace tevir
