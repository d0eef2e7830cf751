#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <tuple>

namespace tevir {

/// Identifies an episode on the wire: the publishing environment or robot cell, and its
/// episode counter.
struct EpisodeKey {
  std::string source;
  uint64_t episode = 0;

  bool operator==(const EpisodeKey& o) const { return episode == o.episode && source == o.source; }
  bool operator<(const EpisodeKey& o) const {
    return std::tie(source, episode) < std::tie(o.source, o.episode);
  }
  /// "source#episode", for logs and messages.
  std::string ToString() const { return source + "#" + std::to_string(episode); }
};

struct EpisodeKeyHash {
  size_t operator()(const EpisodeKey& k) const {
    return std::hash<std::string>()(k.source) * 1000003u ^ std::hash<uint64_t>()(k.episode);
  }
};

}  // namespace tevir
