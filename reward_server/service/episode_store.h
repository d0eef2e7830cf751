#pragma once

// What a restarted server needs to go on with an episode: its plan's latents and its progress
// pointer M (with the step at which M last changed), one file per episode in the state folder
// (`state.dir`, docs/operations.md "Restart"). Written when the plan is made and when M
// changes (at most H times an episode), removed when the episode ends.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "reward_server/core/multi_view.h"
#include "reward_server/service/episode_key.h"

namespace tevir {

struct SavedEpisode {
  std::vector<MultiViewLatent> plan;
  int m = 1;
  int64_t last_step = -1;  ///< the step whose reward set M (the last one saved)
};

/// Thread-safe (files are written whole, through a temporary and a rename).
class EpisodeStore {
 public:
  /// Creates `dir` if needed. Throws InvalidArgument if it cannot.
  explicit EpisodeStore(std::string dir);

  /// Saves the episode's state; an error is logged, never thrown (the episode goes on).
  void Save(const EpisodeKey& key, const SavedEpisode& state) const;
  /// The saved state of `key`, if a readable file for exactly that key is there.
  std::optional<SavedEpisode> Load(const EpisodeKey& key) const;
  /// Whether a state file for `key` is there (it need not be readable).
  bool Has(const EpisodeKey& key) const;
  /// Whether any episode's state file is there (the server was stopped with live episodes).
  bool Any() const;
  void Remove(const EpisodeKey& key) const;

  const std::string& dir() const { return dir_; }

 private:
  std::string PathOf(const EpisodeKey& key) const;
  std::string dir_;
};

}  // namespace tevir
