#include "clients/eval/metrics.h"

#include <cmath>

#include <gtest/gtest.h>

namespace tevir::eval {
namespace {

TEST(AurocTest, SeparationOrderAndTies) {
  EXPECT_DOUBLE_EQ(Auroc({3, 4, 1, 2}, {true, true, false, false}), 1.0);
  EXPECT_DOUBLE_EQ(Auroc({1, 2, 3, 4}, {true, true, false, false}), 0.0);
  EXPECT_DOUBLE_EQ(Auroc({1, 1, 1, 1}, {true, false, true, false}), 0.5);
  // One of the 2 × 2 pairs is ordered the wrong way: 3/4.
  EXPECT_DOUBLE_EQ(Auroc({4, 2, 3, 1}, {true, true, false, false}), 0.75);
  EXPECT_TRUE(std::isnan(Auroc({1, 2}, {true, true})));
  EXPECT_THROW(Auroc({1, 2}, {true}), std::exception);
}

TEST(SpearmanTest, RanksNotValues) {
  EXPECT_DOUBLE_EQ(Spearman({1, 2, 3, 4}, {10, 20, 30, 40}), 1.0);
  EXPECT_DOUBLE_EQ(Spearman({1, 2, 3, 4}, {1, 100, 1000, 1e6}), 1.0);  // monotone, not linear
  EXPECT_DOUBLE_EQ(Spearman({1, 2, 3, 4}, {4, 3, 2, 1}), -1.0);
  // Textbook case: d = (0, 1, -1), 1 - 6·2 / (3·8) = 0.5.
  EXPECT_NEAR(Spearman({1, 2, 3}, {1, 3, 2}), 0.5, 1e-12);
  EXPECT_TRUE(std::isnan(Spearman({1, 1, 1}, {1, 2, 3})));
  EXPECT_TRUE(std::isnan(Spearman({1}, {1})));
}

TEST(ValueOrderCorrelationTest, RewardRisingWithTime) {
  EXPECT_DOUBLE_EQ(ValueOrderCorrelation({0.1, 0.2, 0.2, 0.5}),
                   Spearman({0.1, 0.2, 0.2, 0.5}, {0, 1, 2, 3}));
  EXPECT_GT(ValueOrderCorrelation({0.1, 0.2, 0.2, 0.5}), 0.9);
  EXPECT_LT(ValueOrderCorrelation({0.5, 0.4, 0.1}), -0.99);
  EXPECT_DOUBLE_EQ(FiniteMean({1.0, NAN, 3.0}), 2.0);
  EXPECT_TRUE(std::isnan(FiniteMean({NAN})));
}

}  // namespace
}  // namespace tevir::eval
