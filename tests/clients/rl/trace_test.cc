// tevir-rl trace's scripted hold policy: parsed from "hold:X,Y,...", it drives the first state
// entries to the target and keeps them there.

#include "clients/rl/trace.h"

#include <gtest/gtest.h>

#include "base/check.h"
#include "tests/clients/rl/point_mass.h"

namespace tevir::rl {
namespace {

TEST(TraceTest, HoldPolicyDrivesTheStateToItsTargetAndStays) {
  const TracePolicy hold = ParseHoldPolicy("hold:0.5,-0.25");
  EXPECT_EQ(hold.kind, TracePolicy::kHold);
  EXPECT_EQ(hold.name, "hold:0.5,-0.25");
  TracePolicy policy = hold;
  policy.hold_gain = 3.0;  // the point mass moves 0.15 per unit action: 0.45 of the distance
  testing::PointMass env(40);
  const nlohmann::json e = TraceEpisode(&env, policy, 3);
  const nlohmann::json& steps = e["steps"];
  ASSERT_EQ(steps.size(), 41u);
  // From anywhere in [-1, 1]^2 the target is reached within 20 steps, and held.
  for (size_t t = 20; t < steps.size(); ++t) {
    const std::vector<double> s = steps[t]["state"].get<std::vector<double>>();
    EXPECT_NEAR(s[0], 0.5, 0.02) << "step " << t;
    EXPECT_NEAR(s[1], -0.25, 0.02) << "step " << t;
  }
}

TEST(TraceTest, HoldPolicyRefusesWhatIsNotATarget) {
  for (const char* bad : {"hold:", "hold:1,,2", "hold:1,x", "hold:1,nan", "hold 1,2", "1,2,3"}) {
    EXPECT_THROW(ParseHoldPolicy(bad), InvalidArgument) << bad;
  }
  testing::PointMass env(5);
  // More numbers than the environment has actions.
  EXPECT_THROW(TraceEpisode(&env, ParseHoldPolicy("hold:0,0,0"), 1), InvalidArgument);
}

}  // namespace
}  // namespace tevir::rl
