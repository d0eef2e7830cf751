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
  /// "source#episode", for logs and messages; a source over 64 bytes is cut (its length said),
  /// so that a hostile source cannot make every log line huge.
  std::string ToString() const {
    const std::string s = source.size() <= 64 ? source
                                              : source.substr(0, 48) + "...(" +
                                                    std::to_string(source.size()) + " bytes)";
    return s + "#" + std::to_string(episode);
  }
};

struct EpisodeKeyHash {
  size_t operator()(const EpisodeKey& k) const {
    return std::hash<std::string>()(k.source) * 1000003u ^ std::hash<uint64_t>()(k.episode);
  }
};

/// The shard of `key` among `count` servers sharing a domain: FNV-1a over the source's bytes
/// and the episode number's 8 little-endian bytes, modulo count. Spelled out (not std::hash)
/// so that servers of different builds and machines agree.
inline uint32_t ShardOf(const EpisodeKey& key, uint32_t count) {
  uint64_t h = 1469598103934665603ull;
  const auto mix = [&h](unsigned char c) {
    h ^= c;
    h *= 1099511628211ull;
  };
  for (char c : key.source) mix(static_cast<unsigned char>(c));
  for (int i = 0; i < 8; ++i) mix(static_cast<unsigned char>((key.episode >> (8 * i)) & 0xff));
  return count == 0 ? 0 : static_cast<uint32_t>(h % count);
}

}  // namespace tevir
