#include "reward_server/core/projection.h"

#include <bit>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>

#include "base/check.h"

namespace tevir {
namespace {

constexpr char kMagic[] = "tevir-projection";
// Far above any useful projection (3 views of 4096 × 4096), so a corrupt header cannot make the
// loader allocate without bound.
constexpr int64_t kMaxValues = int64_t{1} << 26;

}  // namespace

void LatentProjection::Validate() const {
  TEVIR_THROW_UNLESS(!views.empty(), "a projection needs at least one view");
  TEVIR_THROW_UNLESS(views.size() == maps.size(), "a projection has ", views.size(),
                     " view names and ", maps.size(), " maps");
  std::set<std::string> seen;
  for (size_t v = 0; v < views.size(); ++v) {
    TEVIR_THROW_UNLESS(!views[v].empty() && views[v].find_first_of(" \t\n") == std::string::npos,
                       "projection view ", v, " has an empty or spaced name");
    TEVIR_THROW_UNLESS(seen.insert(views[v]).second, "projection view '", views[v],
                       "' appears twice");
    TEVIR_THROW_UNLESS(maps[v].rows() > 0 && maps[v].cols() > 0 &&
                           maps[v].rows() == maps[0].rows() && maps[v].cols() == maps[0].cols(),
                       "projection map of view '", views[v], "' is ", maps[v].rows(), "x",
                       maps[v].cols(), ", expected ", maps[0].rows(), "x", maps[0].cols(),
                       " (> 0)");
    TEVIR_THROW_UNLESS(maps[v].allFinite(), "projection map of view '", views[v],
                       "' is not finite");
  }
  TEVIR_THROW_UNLESS(note.find('\n') == std::string::npos, "a projection's note is one line");
}

void LatentProjection::CheckFits(const std::vector<std::string>& view_names,
                                 const std::vector<int>& latent_dims) const {
  const std::string from = source.empty() ? std::string("the projection") : "projection " + source;
  TEVIR_THROW_UNLESS(view_names == views, from, " is for other views than the reward's");
  for (size_t v = 0; v < latent_dims.size() && v < maps.size(); ++v) {
    TEVIR_THROW_UNLESS(latent_dims[v] == maps[v].cols(), from, " maps latents of ", maps[v].cols(),
                       " values; view '", views[v], "' has ", latent_dims[v]);
  }
}

MultiViewLatent LatentProjection::Apply(const MultiViewLatent& a) const {
  TEVIR_THROW_UNLESS(a.size() == maps.size(), "projecting ", a.size(), " views with a map of ",
                     maps.size());
  MultiViewLatent out(a.size());
  for (size_t v = 0; v < a.size(); ++v) {
    TEVIR_THROW_UNLESS(a[v].size() == maps[v].cols(), "view '", views[v], "' latent has ",
                       a[v].size(), " values, the projection maps ", maps[v].cols());
    out[v] = maps[v] * a[v];
  }
  return out;
}

std::shared_ptr<const LatentProjection> LoadProjection(const std::string& path) {
  static_assert(std::endian::native == std::endian::little, "the .proj format is little-endian");
  std::ifstream in(path, std::ios::binary);
  TEVIR_THROW_UNLESS(in.good(), "cannot read projection '", path, "'");
  auto out = std::make_shared<LatentProjection>();
  out->source = path;
  std::string line;
  const auto next = [&](const char* what) {
    TEVIR_THROW_UNLESS(static_cast<bool>(std::getline(in, line)), "projection '", path,
                       "' ends before its ", what, " line");
    return std::istringstream(line);
  };
  {
    auto s = next("first");
    std::string magic;
    int version = 0;
    s >> magic >> version;
    TEVIR_THROW_UNLESS(magic == kMagic && version == 1, "'", path,
                       "' is not a tevir projection (version 1)");
  }
  {
    auto s = next("views");
    std::string key, name;
    s >> key;
    TEVIR_THROW_UNLESS(key == "views", "projection '", path, "': expected 'views', got '", key,
                       "'");
    while (s >> name) out->views.push_back(name);
  }
  int64_t rows = 0, cols = 0;
  {
    auto s = next("shape");
    std::string key;
    s >> key >> rows >> cols;
    TEVIR_THROW_UNLESS(key == "shape" && rows > 0 && cols > 0 &&
                           rows * cols * static_cast<int64_t>(out->views.size()) <= kMaxValues,
                       "projection '", path, "' has a bad shape line '", line, "'");
  }
  {
    next("note");
    TEVIR_THROW_UNLESS(line.rfind("note", 0) == 0, "projection '", path,
                       "': expected 'note', got '", line, "'");
    out->note = line.size() > 5 ? line.substr(5) : "";
  }
  next("data");
  TEVIR_THROW_UNLESS(line == "data", "projection '", path, "': expected 'data', got '", line, "'");
  for (size_t v = 0; v < out->views.size(); ++v) {
    Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> m(rows, cols);
    in.read(reinterpret_cast<char*>(m.data()), static_cast<std::streamsize>(rows * cols * 4));
    TEVIR_THROW_UNLESS(in.gcount() == rows * cols * 4, "projection '", path,
                       "' is truncated in view '", out->views[v], "'");
    out->maps.emplace_back(m);
  }
  in.peek();
  TEVIR_THROW_UNLESS(in.eof(), "projection '", path, "' has data after its last view");
  out->Validate();
  return out;
}

void SaveProjection(const LatentProjection& projection, const std::string& path) {
  projection.Validate();
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  TEVIR_THROW_UNLESS(out.good(), "cannot write projection '", path, "'");
  out << kMagic << " 1\nviews";
  for (const std::string& v : projection.views) out << " " << v;
  out << "\nshape " << projection.rows() << " " << projection.cols() << "\nnote " << projection.note
      << "\ndata\n";
  for (const Eigen::MatrixXf& map : projection.maps) {
    const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> m = map;
    out.write(reinterpret_cast<const char*>(m.data()),
              static_cast<std::streamsize>(m.size() * sizeof(float)));
  }
  out.close();
  TEVIR_THROW_UNLESS(out.good(), "cannot write projection '", path, "'");
}

}  // namespace tevir
