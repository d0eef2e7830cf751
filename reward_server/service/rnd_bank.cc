#include "reward_server/service/rnd_bank.h"

#include <filesystem>

#include <spdlog/spdlog.h>

#include "base/check.h"

namespace tevir {
namespace fs = std::filesystem;

RndBank::RndBank(std::string dir, RndConfig prototype)
    : dir_(std::move(dir)), prototype_(prototype) {
  if (!dir_.empty()) {
    std::error_code ec;
    fs::create_directories(dir_, ec);
    TEVIR_THROW_UNLESS(!ec, "cannot create the RND state folder '", dir_, "': ", ec.message());
  }
}

ExplorationTerm* RndBank::ForTask(const std::string& task, int input_dim) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = terms_.find(task);
  if (it != terms_.end()) {
    TEVIR_THROW_UNLESS(it->second->config().input_dim == input_dim, "RND of task '", task,
                       "' takes ", it->second->config().input_dim, " floats, not ", input_dim);
    return it->second.get();
  }
  std::unique_ptr<RndExploration> term;
  const fs::path file = fs::path(dir_) / (task + ".rnd");
  if (!dir_.empty() && fs::exists(file)) {
    try {
      term = RndExploration::Load(file.string());
      if (term->config().input_dim != input_dim) {
        spdlog::warn("RND state {} is for latents of {} floats, not {}: starting afresh",
                     file.string(), term->config().input_dim, input_dim);
        term.reset();
      } else {
        spdlog::info("RND of task '{}' restored from {} ({} updates)", task, file.string(),
                     term->updates());
      }
    } catch (const InvalidArgument& e) {
      spdlog::warn("cannot restore RND of task '{}': {}; starting afresh", task, e.what());
    }
  }
  if (!term) {
    RndConfig c = prototype_;
    c.input_dim = input_dim;
    c.seed = std::hash<std::string>()(task) ^ prototype_.seed;
    term = std::make_unique<RndExploration>(c);
  }
  return (terms_[task] = std::move(term)).get();
}

void RndBank::Save() {
  if (dir_.empty()) return;
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& [task, term] : terms_) {
    try {
      term->Save((fs::path(dir_) / (task + ".rnd")).string());
    } catch (const std::exception& e) {
      spdlog::error("cannot save RND of task '{}': {}", task, e.what());
    }
  }
}

const RndExploration* RndBank::Find(const std::string& task) const {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = terms_.find(task);
  return it == terms_.end() ? nullptr : it->second.get();
}

}  // namespace tevir
