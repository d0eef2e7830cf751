#pragma once

#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "reward_server/model/rnd.h"
#include "reward_server/service/exploration_source.h"

namespace tevir {

/// One RND per task (reward_server/model/rnd.h), kept in `dir` as <task>.rnd when `dir` is not
/// empty: a task's state is restored from there when first used, and Save() writes every
/// task's. A saved state of another input size is not used (a fresh RND starts, with a
/// warning). Thread-safe.
class RndBank final : public ExplorationSource {
 public:
  /// `prototype` gives the sizes; input_dim and seed are set per task.
  RndBank(std::string dir, RndConfig prototype);
  ExplorationTerm* ForTask(const std::string& task, int input_dim) override;
  void Save() override;
  /// The RND of `task`, or nullptr if it was not used yet.
  const RndExploration* Find(const std::string& task) const;

 private:
  std::string dir_;
  RndConfig prototype_;
  mutable std::mutex mutex_;
  std::map<std::string, std::unique_ptr<RndExploration>> terms_;
};

}  // namespace tevir
