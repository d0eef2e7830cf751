#include "reward_server/core/similarity.h"

#include <gtest/gtest.h>

#include "base/check.h"

namespace tevir {
namespace {

Eigen::VectorXf V(std::initializer_list<float> x) {
  Eigen::VectorXf v(static_cast<Eigen::Index>(x.size()));
  Eigen::Index i = 0;
  for (float f : x) v[i++] = f;
  return v;
}

// Cosine is scale-invariant and spans [-1, 1].
TEST(SimilarityTest, CosineBasics) {
  EXPECT_NEAR(Cosine(V({1, 0}), V({5, 0})), 1.0, 1e-12);
  EXPECT_NEAR(Cosine(V({1, 0}), V({-2, 0})), -1.0, 1e-12);
  EXPECT_NEAR(Cosine(V({1, 0}), V({0, 3})), 0.0, 1e-12);
  EXPECT_NEAR(Cosine(V({1, 1}), V({1, 0})), 1.0 / std::sqrt(2.0), 1e-7);
}

// A zero vector has no direction: its cosine with anything is 0 (documented convention).
TEST(SimilarityTest, ZeroVectorGivesZero) { EXPECT_EQ(Cosine(V({0, 0}), V({1, 2})), 0.0); }

// Size mismatches are caller errors.
TEST(SimilarityTest, SizeMismatchThrows) {
  EXPECT_THROW(Cosine(V({1, 0}), V({1, 0, 0})), InvalidArgument);
  EXPECT_THROW(ViewSimilarity({V({1})}, {V({1}), V({1})}, {1.0}), InvalidArgument);
}

// The multi-view similarity is the weight-normalised average of per-view cosines.
TEST(SimilarityTest, WeightedAverage) {
  const MultiViewLatent a = {V({1, 0}), V({1, 0}), V({0, 1})};
  const MultiViewLatent b = {V({1, 0}), V({-1, 0}), V({1, 0})};
  // cosines 1, -1, 0 with weights 0.5, 0.8, 0.4
  EXPECT_NEAR(ViewSimilarity(a, b, {0.5, 0.8, 0.4}), (0.5 - 0.8) / 1.7, 1e-9);
  // a zero weight removes a view
  EXPECT_NEAR(ViewSimilarity(a, b, {1.0, 0.0, 0.0}), 1.0, 1e-9);
}

TEST(SimilarityTest, MeanOfFramesAndSubtract) {
  const std::vector<MultiViewLatent> frames = {{V({1, 2}), V({0})}, {V({3, 0}), V({4})}};
  const MultiViewLatent mean = MeanOfFrames(frames);
  ASSERT_EQ(mean.size(), 2u);
  EXPECT_FLOAT_EQ(mean[0][0], 2.0f);
  EXPECT_FLOAT_EQ(mean[0][1], 1.0f);
  EXPECT_FLOAT_EQ(mean[1][0], 2.0f);
  const MultiViewLatent d = Subtract(frames[0], mean);
  EXPECT_FLOAT_EQ(d[0][0], -1.0f);
  EXPECT_FLOAT_EQ(d[0][1], 1.0f);
  EXPECT_FLOAT_EQ(d[1][0], -2.0f);
  EXPECT_THROW(MeanOfFrames({}), InvalidArgument);
  EXPECT_THROW(MeanOfFrames({{V({1})}, {V({1, 2})}}), InvalidArgument);
  EXPECT_THROW(MeanOfFrames({{V({1})}, {V({1}), V({1})}}), InvalidArgument);
  EXPECT_THROW(Subtract({V({1})}, {V({1}), V({2})}), InvalidArgument);
  EXPECT_THROW(Subtract({V({1})}, {V({1, 2})}), InvalidArgument);
}

}  // namespace
}  // namespace tevir
