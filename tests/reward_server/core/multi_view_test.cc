#include "reward_server/core/multi_view.h"

#include <cmath>

#include <gtest/gtest.h>

#include "base/check.h"

namespace tevir {
namespace {

// A view set validates names and weights and finds views by name.
TEST(ViewSetTest, ValidatesAndLooksUp) {
  const ViewSet ok{{"left", "top"}, {0.5, 0.0}};
  EXPECT_NO_THROW(ok.Validate());
  EXPECT_EQ(ok.IndexOf("top"), 1);
  EXPECT_EQ(ok.IndexOf("close"), -1);
  EXPECT_THROW((ViewSet{{}, {}}.Validate()), InvalidArgument);
  EXPECT_THROW((ViewSet{{"a"}, {1.0, 2.0}}.Validate()), InvalidArgument);
  EXPECT_THROW((ViewSet{{""}, {1.0}}.Validate()), InvalidArgument);
  EXPECT_THROW((ViewSet{{"a"}, {-1.0}}.Validate()), InvalidArgument);
  EXPECT_THROW((ViewSet{{"a"}, {NAN}}.Validate()), InvalidArgument);
}

}  // namespace
}  // namespace tevir
