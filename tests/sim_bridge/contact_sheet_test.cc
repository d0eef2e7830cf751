#include "sim_bridge/contact_sheet.h"

#include <gtest/gtest.h>

namespace tevir::sim {
namespace {

// A sheet of two tasks has one row per task of six scaled views, and is not blank.
TEST(ContactSheetTest, TwoTasks) {
  const RgbImage sheet = MakeContactSheet({"button-press", "window-open"}, 0, 64, 1, "");
  EXPECT_EQ(sheet.height, 28 + 2 * (64 + 4));
  EXPECT_EQ(sheet.width, 200 + 6 * 64 + 8);
  size_t non_white = 0;
  for (uint8_t p : sheet.pixels) non_white += p < 250 ? 1 : 0;
  EXPECT_GT(non_white, sheet.pixels.size() / 4);
}

}  // namespace
}  // namespace tevir::sim
