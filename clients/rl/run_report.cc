#include "clients/rl/run_report.h"

#include <cstdio>
#include <fstream>

#include "clients/plot.h"

namespace tevir::rl {

using clients::PlotPanel;
using clients::PlotSeries;
using clients::WritePanels;

void WriteRunReport(const std::string& out_dir, const RlConfig& c,
                    const std::vector<EvalRow>& rows) {
  if (rows.empty()) return;
  PlotSeries success{"success", {}, {}, {}, {}};
  PlotSeries tevir{"TeViR return", {}, {}, {}, {}};
  PlotSeries shaped{"shaped return", {}, {}, {}, {}};
  for (const EvalRow& r : rows) {
    for (PlotSeries* s : {&success, &tevir, &shaped}) s->x.push_back(r.env_steps);
    success.y.push_back(r.success_rate);
    tevir.y.push_back(r.tevir_return);
    shaped.y.push_back(r.shaped_return);
  }
  // ASCII only: OpenCV's Hershey fonts draw nothing else.
  const std::string name = c.task + ", " + RewardModeName(c.mode) + ", seed " +
                           std::to_string(c.seed) + (c.progress_feature ? ", +M" : "");
  PlotPanel p1{name + ": success", "env steps", "success rate", {success}, 0.0, 1.0};
  PlotPanel p2{"evaluation returns", "env steps", "return", {tevir, shaped}, {}, {}};
  WritePanels(out_dir + "/curves.png", {p1, p2}, 2);

  const EvalRow& last = rows.back();
  std::ofstream md(out_dir + "/report.md");
  md << "# tevir-rl: " << name << "\n\n"
     << "SAC learns from the low-dimensional `Observation.state`"
     << (c.progress_feature ? " plus M_t/H" : "") << "; its reward is `" << RewardModeName(c.mode)
     << "`"
     << (UsesServerReward(c.mode) ? ", composed from the reward server's components, which come "
                                    "only from the camera images"
         : c.mode == RewardMode::kStateOracle
             ? ", TeViR's equations on the simulator's state against the "
               "scripted expert's key-frame states (a diagnostic)"
             : ", from the simulator")
     << ". Evaluation: the actor's mean action on " << c.eval_episodes << " held-out seeds from "
     << c.eval_first_seed << "; success is Meta-World's rule (success at any step).\n\n"
     << "Settings: " << c.envs << " environments, " << c.env_steps << " env steps, "
     << c.random_steps << " random steps, "
     << (c.expert_steps > 0 ? std::to_string(c.expert_steps) + " steps of expert episodes, " : "")
     << "UTD " << c.utd << ", batch " << c.batch_size << ", " << c.sac.layers << "×" << c.sac.hidden
     << " networks, γ " << c.sac.gamma << ", β " << c.beta << ", reward scale " << c.reward_scale
     << (c.normalize_reward ? " / running std" : "") << ".\n\n";
  if (c.mode == RewardMode::kStateOracle) {
    md << "State oracle: σ = exp(−d / " << c.oracle_length_m << " m), d the hand's distance"
       << (c.oracle_object ? " plus the object's" : "") << ", a frame reached within "
       << c.oracle_reach_m << " m, α " << c.oracle_alpha << ", r_dist against "
       << (c.oracle_dist_to == "farthest" ? "ŝ_{M−1}" : "ŝ_{h*}")
       << (c.oracle_dist ? "" : ", not paid (no-dist)")
       << (c.oracle_final == "object" ? ", the final-frame test on the object alone" : "");
    if (c.oracle_final_fraction > 0)
      md << " within " << c.oracle_final_fraction << " of the object's travel in the plan";
    if (c.oracle_final_weight != 1.0)
      md << ", the final-frame term weighted " << c.oracle_final_weight;
    if (c.oracle_skip > 0) md << ", the pointer passing up to " << c.oracle_skip << " frames";
    if (c.oracle_progress_from == "pointer") md << ", r_prog from the pointer (α·(M_{t+1} − 1))";
    md << ".\n\n";
  }
  if (UsesServerReward(c.mode) && !c.reward_source.empty()) {
    md << "Reward server: " << c.reward_source << ".\n\n";
  }
  md << "![curves](curves.png)\n\n"
     << "| env steps | success | TeViR return | shaped return | mode return | final M | M = H at "
        "step | mean r_dist | mean r_prog | wall s |\n|---|---|---|---|---|---|---|---|---|---|\n";
  for (const EvalRow& r : rows) {
    char line[256];
    std::snprintf(line, sizeof(line),
                  "| %lld | %.2f | %.1f | %.1f | %.1f | %.2f | %.1f | %.3f | %.3f | %.0f |\n",
                  static_cast<long long>(r.env_steps), r.success_rate, r.tevir_return,
                  r.shaped_return, r.mode_return, r.final_m, r.full_unlock_step, r.dist_mean,
                  r.prog_mean, r.wall_s);
    md << line;
  }
  char line[512];
  std::snprintf(line, sizeof(line),
                "\nThroughput: %.1f env steps/s of training, %.1f updates/s of learner time. "
                "Dropped transitions: %lld; episodes lost to a missing server: %lld.\n\n"
                "Time (s, summed over environment threads): sim %.0f, waiting for rewards %.0f, "
                "acting %.0f, waiting for the learner %.0f; learner updates %.0f.\n",
                last.env_steps_per_s, last.updates_per_s, static_cast<long long>(last.dropped),
                static_cast<long long>(last.lost_episodes), last.time_s.sim, last.time_s.reward,
                last.time_s.act, last.time_s.throttle, last.time_s.learn);
  md << line;
}

}  // namespace tevir::rl
