#include "clients/synthetic_scene.h"

#include <gtest/gtest.h>

namespace tevir {
namespace {

// The scene is reproducible per seed, differs across seeds, and changes over the episode.
TEST(SyntheticSceneTest, SeededAndAnimated) {
  const SyntheticScene a(7);
  const SyntheticScene b(7);
  const SyntheticScene c(8);
  const auto fa = a.Render(a.ExpertState(0.5));
  EXPECT_EQ(fa.size(), 3u);
  EXPECT_EQ(fa[0].width, 64);
  EXPECT_EQ(fa[2].pixels, b.Render(b.ExpertState(0.5))[2].pixels);
  EXPECT_NE(fa[0].pixels, c.Render(c.ExpertState(0.5))[0].pixels);
  EXPECT_NE(fa[1].pixels, a.Render(a.ExpertState(0.9))[1].pixels);
  EXPECT_GT(a.ExpertState(1.0).drawer_open, 0.99);
  EXPECT_EQ(a.RandomState(10).drawer_open, 0.0);
}

}  // namespace
}  // namespace tevir
