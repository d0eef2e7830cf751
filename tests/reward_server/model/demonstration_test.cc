#include "reward_server/model/demonstration.h"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "base/check.h"
#include "clients/synthetic_scene.h"

namespace tevir {
namespace {

namespace fs = std::filesystem;

fs::path TempDir(const std::string& name) {
  const fs::path p =
      fs::temp_directory_path() / ("tevir_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  return p;
}

// A saved demonstration loads back pixel for pixel, with its metadata.
TEST(DemonstrationTest, RoundTrip) {
  const fs::path dir = TempDir("demo_roundtrip");
  const Demonstration demo = SyntheticScene(3).ExpertDemo(6);
  SaveDemonstration(dir.string(), demo);
  const Demonstration back = LoadDemonstration(dir.string(), {"top", "left"});
  ASSERT_EQ(back.frames.size(), 6u);
  EXPECT_EQ(back.views, (std::vector<std::string>{"top", "left"}));
  EXPECT_EQ(back.frames[4][0].pixels, demo.frames[4][1].pixels);  // PNG is lossless
  EXPECT_EQ(back.success_step, 5);
  EXPECT_EQ(back.text, "Open a drawer.");
  fs::remove_all(dir);
}

// Missing views, uneven frame counts and bad metadata are named in the error.
TEST(DemonstrationTest, ReportsBrokenFolders) {
  const fs::path dir = TempDir("demo_broken");
  SaveDemonstration(dir.string(), SyntheticScene(3).ExpertDemo(4));
  EXPECT_THROW(LoadDemonstration(dir.string(), {"wrist"}), InvalidArgument);
  fs::remove(dir / "top" / "000003.png");
  try {
    LoadDemonstration(dir.string(), {"left", "top"});
    FAIL() << "uneven frame counts accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("3 frames"), std::string::npos) << e.what();
  }
  std::ofstream(dir / "episode.json") << "{not json";
  EXPECT_THROW(LoadDemonstration(dir.string(), {"left"}), InvalidArgument);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace tevir
