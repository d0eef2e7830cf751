#include "reward_server/service/episode_store.h"

#include <cstdio>
#include <filesystem>
#include <fstream>

#include <spdlog/spdlog.h>

#include "base/check.h"

namespace tevir {
namespace {

namespace fs = std::filesystem;

constexpr char kMagic[8] = {'T', 'E', 'V', 'I', 'R', 'E', 'P', '1'};

template <typename T>
void Put(std::ostream& out, const T& v) {
  out.write(reinterpret_cast<const char*>(&v), sizeof(v));
}
template <typename T>
bool Get(std::istream& in, T* v) {
  return static_cast<bool>(in.read(reinterpret_cast<char*>(v), sizeof(*v)));
}

}  // namespace

EpisodeStore::EpisodeStore(std::string dir) : dir_(std::move(dir)) {
  std::error_code ec;
  fs::create_directories(dir_, ec);
  TEVIR_THROW_UNLESS(!ec && fs::is_directory(dir_), "cannot create the state folder '", dir_,
                     "': ", ec.message());
}

std::string EpisodeStore::PathOf(const EpisodeKey& key) const {
  // The shard hash over 2^32 names the file; the key inside the file is checked on load.
  char name[48];
  std::snprintf(name, sizeof(name), "%08x-%016llx.episode", ShardOf(key, 0xffffffffu),
                static_cast<unsigned long long>(key.episode));
  return (fs::path(dir_) / name).string();
}

void EpisodeStore::Save(const EpisodeKey& key, const SavedEpisode& s) const {
  const std::string path = PathOf(key);
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out.write(kMagic, sizeof(kMagic));
    Put(out, static_cast<uint32_t>(key.source.size()));
    out.write(key.source.data(), static_cast<std::streamsize>(key.source.size()));
    Put(out, key.episode);
    Put(out, static_cast<int32_t>(s.m));
    Put(out, s.last_step);
    Put(out, static_cast<uint32_t>(s.plan.size()));
    for (const MultiViewLatent& frame : s.plan) {
      Put(out, static_cast<uint32_t>(frame.size()));
      for (const Eigen::VectorXf& v : frame) {
        Put(out, static_cast<uint32_t>(v.size()));
        out.write(reinterpret_cast<const char*>(v.data()),
                  static_cast<std::streamsize>(v.size() * sizeof(float)));
      }
    }
    if (!out) {
      spdlog::warn("episode {}: state not saved to {}", key.ToString(), tmp);
      return;
    }
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) spdlog::warn("episode {}: state not saved: {}", key.ToString(), ec.message());
}

bool EpisodeStore::Any() const {
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir_, ec)) {
    if (entry.path().extension() == ".episode") return true;
  }
  return false;
}

bool EpisodeStore::Has(const EpisodeKey& key) const {
  std::error_code ec;
  return std::filesystem::exists(PathOf(key), ec);
}

std::optional<SavedEpisode> EpisodeStore::Load(const EpisodeKey& key) const {
  std::ifstream in(PathOf(key), std::ios::binary);
  if (!in) return std::nullopt;
  char magic[sizeof(kMagic)];
  if (!in.read(magic, sizeof(magic)) || !std::equal(magic, magic + sizeof(magic), kMagic)) {
    return std::nullopt;
  }
  uint32_t n = 0;
  if (!Get(in, &n) || n > 1u << 20) return std::nullopt;
  std::string source(n, '\0');
  uint64_t episode = 0;
  if (!in.read(source.data(), n) || !Get(in, &episode)) return std::nullopt;
  if (source != key.source || episode != key.episode) return std::nullopt;  // another key's
  SavedEpisode s;
  int32_t m = 1;
  uint32_t frames = 0;
  if (!Get(in, &m) || !Get(in, &s.last_step) || !Get(in, &frames) || frames > 1024) {
    return std::nullopt;
  }
  s.m = m;
  for (uint32_t h = 0; h < frames; ++h) {
    uint32_t views = 0;
    if (!Get(in, &views) || views > 64) return std::nullopt;
    MultiViewLatent frame;
    for (uint32_t v = 0; v < views; ++v) {
      uint32_t dim = 0;
      if (!Get(in, &dim) || dim > 1u << 24) return std::nullopt;
      Eigen::VectorXf z(dim);
      if (!in.read(reinterpret_cast<char*>(z.data()), static_cast<std::streamsize>(dim * 4))) {
        return std::nullopt;
      }
      frame.push_back(std::move(z));
    }
    s.plan.push_back(std::move(frame));
  }
  return s;
}

void EpisodeStore::Remove(const EpisodeKey& key) const {
  std::error_code ec;
  fs::remove(PathOf(key), ec);
}

}  // namespace tevir
