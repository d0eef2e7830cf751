#include "reward_server/core/key_frames.h"

#include <gtest/gtest.h>

#include "base/check.h"

namespace tevir {
namespace {

// Key frames run uniformly from the first frame to `last`, both included.
TEST(KeyFramesTest, UniformIncludingEnds) {
  EXPECT_EQ(KeyFrameIndices(7, 8), (std::vector<int>{0, 1, 2, 3, 4, 5, 6, 7}));
  EXPECT_EQ(KeyFrameIndices(39, 8), (std::vector<int>{0, 6, 11, 17, 22, 28, 33, 39}));
  EXPECT_EQ(KeyFrameIndices(3, 8), (std::vector<int>{0, 0, 1, 1, 2, 2, 3, 3}));
  EXPECT_EQ(KeyFrameIndices(10, 1), (std::vector<int>{0}));
}

// Bad arguments are rejected.
TEST(KeyFramesTest, RejectsBadArguments) {
  EXPECT_THROW(KeyFrameIndices(5, 0), InvalidArgument);
  EXPECT_THROW(KeyFrameIndices(-1, 8), InvalidArgument);
}

}  // namespace
}  // namespace tevir
