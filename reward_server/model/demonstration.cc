#include "reward_server/model/demonstration.h"

#include <cstdio>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "base/check.h"

namespace tevir {
namespace fs = std::filesystem;
namespace {

std::string FrameName(int t) {
  char name[32];
  std::snprintf(name, sizeof(name), "%06d.png", t);
  return name;
}

}  // namespace

Demonstration LoadDemonstration(const std::string& dir, const std::vector<std::string>& views) {
  TEVIR_THROW_UNLESS(fs::is_directory(dir), "demonstration folder '", dir, "' does not exist");
  TEVIR_THROW_UNLESS(!views.empty(), "no views asked for from demonstration '", dir, "'");
  Demonstration demo;
  demo.views = views;

  // Count frames per view: 000000.png, 000001.png, ... without gaps.
  int count = -1;
  for (const std::string& view : views) {
    const fs::path view_dir = fs::path(dir) / view;
    TEVIR_THROW_UNLESS(fs::is_directory(view_dir), "demonstration '", dir, "' has no view folder '",
                       view, "'");
    int n = 0;
    while (fs::exists(view_dir / FrameName(n))) ++n;
    TEVIR_THROW_UNLESS(n > 0, "view folder '", view_dir.string(), "' has no frame ", FrameName(0));
    TEVIR_THROW_UNLESS(count < 0 || n == count, "view '", view, "' of '", dir, "' has ", n,
                       " frames, other views have ", count);
    count = n;
  }

  demo.frames.resize(count);
  for (int t = 0; t < count; ++t) {
    for (const std::string& view : views) {
      RgbImage image = ReadImageFile((fs::path(dir) / view / FrameName(t)).string());
      if (!demo.frames.empty() && !demo.frames[0].empty()) {
        TEVIR_THROW_UNLESS(
            image.width == demo.frames[0][0].width && image.height == demo.frames[0][0].height,
            "frame ", t, " of view '", view, "' is ", image.width, "x", image.height,
            ", frame 0 is ", demo.frames[0][0].width, "x", demo.frames[0][0].height);
      }
      demo.frames[t].push_back(std::move(image));
    }
  }

  // Optional metadata.
  const fs::path meta = fs::path(dir) / "episode.json";
  if (fs::exists(meta)) {
    std::ifstream in(meta);
    nlohmann::json j;
    try {
      in >> j;
    } catch (const nlohmann::json::exception& e) {
      TEVIR_THROW_UNLESS(false, "cannot parse '", meta.string(), "': ", e.what());
    }
    if (j.contains("success_step") && j["success_step"].is_number_integer()) {
      demo.success_step = j["success_step"].get<int>();
      TEVIR_THROW_UNLESS(demo.success_step < count, "success_step ", demo.success_step,
                         " is past the last frame ", count - 1, " of '", dir, "'");
    }
    if (j.contains("text") && j["text"].is_string()) demo.text = j["text"].get<std::string>();
  }
  return demo;
}

void SaveDemonstration(const std::string& dir, const Demonstration& demo) {
  for (size_t v = 0; v < demo.views.size(); ++v) {
    const fs::path view_dir = fs::path(dir) / demo.views[v];
    std::error_code ec;
    fs::create_directories(view_dir, ec);
    TEVIR_THROW_UNLESS(!ec, "cannot create '", view_dir.string(), "': ", ec.message());
    for (size_t t = 0; t < demo.frames.size(); ++t) {
      WriteImageFile((view_dir / FrameName(static_cast<int>(t))).string(), demo.frames[t][v]);
    }
  }
  nlohmann::json j;
  j["success_step"] = demo.success_step;
  j["text"] = demo.text;
  j["views"] = demo.views;
  j["steps"] = demo.frames.size();
  std::ofstream out(fs::path(dir) / "episode.json");
  out << j.dump(2) << "\n";
  TEVIR_THROW_UNLESS(out.good(), "cannot write episode.json in '", dir, "'");
}

}  // namespace tevir
