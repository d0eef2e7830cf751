#pragma once

#include <string>

#include "reward_server/core/exploration.h"

namespace tevir {

/// Where a server's episodes get their exploration term: one per task (RND learns what that
/// task's observations look like), shared by the task's episodes. Implementations are
/// thread-safe and their terms outlive every episode that uses them.
class ExplorationSource {
 public:
  virtual ~ExplorationSource() = default;
  /// The term for `task`, over latents of `input_dim` floats in all (created on first use).
  /// Throws InvalidArgument if it cannot be made.
  virtual ExplorationTerm* ForTask(const std::string& task, int input_dim) = 0;
  /// Persists the state (e.g. to disk); a no-op where there is nothing to keep.
  virtual void Save() = 0;
};

}  // namespace tevir
