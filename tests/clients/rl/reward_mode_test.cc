#include "clients/rl/reward_mode.h"

#include <gtest/gtest.h>

#include "base/check.h"

namespace tevir::rl {
namespace {

RewardParts Parts() {
  RewardParts p;
  p.dist = 0.93;
  p.prog = 0.375;
  p.expl = 0.12;
  p.total = p.dist + p.prog + p.expl;
  p.m = 4;
  p.sparse = 1.0;
  p.shaped = 6.5;
  p.oracle = 1.7;
  p.oracle_m = 3;
  return p;
}

// The progress feature shows the server's M_t, or in mode state-oracle the oracle's pointer after
// the step.
TEST(RewardModeTest, TheFeaturePointerIsTheOraclesWhereItRewards) {
  RewardParts p = Parts();
  EXPECT_EQ(FeaturePointer(p), 4u);
  p.oracle_m_next = 5;
  EXPECT_EQ(FeaturePointer(p), 5u);
}

// Each mode takes exactly the components the docs name; the ablations drop one term each.
TEST(RewardModeTest, EachModeComposesItsComponents) {
  const RewardParts p = Parts();
  EXPECT_DOUBLE_EQ(ComposeReward(RewardMode::kTevir, p), 0.93 + 0.375 + 0.12);
  EXPECT_DOUBLE_EQ(ComposeReward(RewardMode::kTevirPlus, p), p.total);
  EXPECT_DOUBLE_EQ(ComposeReward(RewardMode::kSparse, p), 1.0);
  EXPECT_DOUBLE_EQ(ComposeReward(RewardMode::kShaped, p), 6.5);
  EXPECT_NEAR(ComposeReward(RewardMode::kNoDist, p), 0.375 + 0.12, 1e-12);
  EXPECT_NEAR(ComposeReward(RewardMode::kNoProg, p), 0.93 + 0.12, 1e-12);
  EXPECT_NEAR(ComposeReward(RewardMode::kNoExpl, p), 0.93 + 0.375, 1e-12);
  EXPECT_DOUBLE_EQ(ComposeReward(RewardMode::kStateOracle, p), 1.7);
}

// The parts come from the Reward and from the Observation of the state reached; absent
// sparse/shaped fields count as 0.
TEST(RewardModeTest, PartsOfRewardAndObservation) {
  msg::Reward r;
  r.total = 2.0;
  r.dist = 0.9;
  r.prog = 1.1;
  r.m = 3;
  msg::Observation o;
  o.has_sparse = true;
  o.sparse_reward = 1.0;
  o.has_shaped = true;
  o.shaped_reward = 4.0;
  RewardParts p = PartsOf(r, o);
  EXPECT_EQ(p.m, 3u);
  EXPECT_DOUBLE_EQ(p.total, 2.0);
  EXPECT_DOUBLE_EQ(p.sparse, 1.0);
  EXPECT_DOUBLE_EQ(p.shaped, 4.0);
  o.has_sparse = false;
  o.has_shaped = false;
  p = PartsOf(r, o);
  EXPECT_DOUBLE_EQ(p.sparse, 0.0);
  EXPECT_DOUBLE_EQ(p.shaped, 0.0);
}

// Names round-trip, an unknown one is refused with the list; TeViR+ asks the server for the
// sparse reward, the other modes ask it not to, and every mode sets β.
TEST(RewardModeTest, NamesAndOverrides) {
  for (RewardMode m : AllRewardModes()) EXPECT_EQ(ParseRewardMode(RewardModeName(m)), m);
  try {
    ParseRewardMode("dense");
    FAIL() << "no error";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("no-expl"), std::string::npos) << e.what();
  }
  for (RewardMode m : AllRewardModes()) {
    const msg::RewardOverrides o = OverridesFor(m, 0.05);
    EXPECT_TRUE(o.has_use_sparse);
    EXPECT_EQ(o.use_sparse, m == RewardMode::kTevirPlus) << RewardModeName(m);
    EXPECT_TRUE(o.has_beta);
    EXPECT_DOUBLE_EQ(o.beta, 0.05);
  }
  EXPECT_FALSE(UsesServerReward(RewardMode::kSparse));
  EXPECT_FALSE(UsesServerReward(RewardMode::kShaped));
  EXPECT_FALSE(UsesServerReward(RewardMode::kStateOracle));
  EXPECT_TRUE(UsesServerReward(RewardMode::kNoProg));
}

}  // namespace
}  // namespace tevir::rl
