#include "clients/rl/reward_mode.h"

#include "base/check.h"

namespace tevir::rl {

const char* RewardModeName(RewardMode mode) {
  switch (mode) {
    case RewardMode::kTevir:
      return "tevir";
    case RewardMode::kTevirPlus:
      return "tevir+";
    case RewardMode::kSparse:
      return "sparse";
    case RewardMode::kShaped:
      return "shaped";
    case RewardMode::kNoDist:
      return "no-dist";
    case RewardMode::kNoProg:
      return "no-prog";
    case RewardMode::kNoExpl:
      return "no-expl";
    case RewardMode::kStateOracle:
      return "state-oracle";
  }
  return "?";
}

std::vector<RewardMode> AllRewardModes() {
  return {RewardMode::kTevir,  RewardMode::kTevirPlus,  RewardMode::kSparse,
          RewardMode::kShaped, RewardMode::kNoDist,     RewardMode::kNoProg,
          RewardMode::kNoExpl, RewardMode::kStateOracle};
}

RewardMode ParseRewardMode(const std::string& name) {
  for (RewardMode m : AllRewardModes()) {
    if (name == RewardModeName(m)) return m;
  }
  TEVIR_THROW_UNLESS(
      false, "unknown reward mode '", name,
      "' (tevir, tevir+, sparse, shaped, no-dist, no-prog, no-expl or state-oracle)");
  return RewardMode::kTevir;
}

bool UsesServerReward(RewardMode mode) {
  return mode != RewardMode::kSparse && mode != RewardMode::kShaped &&
         mode != RewardMode::kStateOracle;
}

RewardParts PartsOf(const msg::Reward& reward, const msg::Observation& obs) {
  RewardParts p;
  p.total = reward.total;
  p.dist = reward.dist;
  p.prog = reward.prog;
  p.expl = reward.expl;
  p.m = reward.m;
  p.h_star = reward.h_star;
  p.sparse = obs.has_sparse ? obs.sparse_reward : 0.0;
  p.shaped = obs.has_shaped ? obs.shaped_reward : 0.0;
  return p;
}

double ComposeReward(RewardMode mode, const RewardParts& p) {
  switch (mode) {
    case RewardMode::kTevir:
    case RewardMode::kTevirPlus:
      return p.total;
    case RewardMode::kSparse:
      return p.sparse;
    case RewardMode::kShaped:
      return p.shaped;
    case RewardMode::kNoDist:
      return p.total - p.dist;
    case RewardMode::kNoProg:
      return p.total - p.prog;
    case RewardMode::kNoExpl:
      return p.total - p.expl;
    case RewardMode::kStateOracle:
      return p.oracle;
  }
  return 0.0;
}

msg::RewardOverrides OverridesFor(RewardMode mode, double beta) {
  msg::RewardOverrides o;
  o.has_use_sparse = true;
  o.use_sparse = mode == RewardMode::kTevirPlus;
  o.has_beta = true;
  o.beta = beta;
  return o;
}

}  // namespace tevir::rl
