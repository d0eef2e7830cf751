# docs/rl/sac-ln-utd4-oracle-monotone.yaml's form, with r_prog's first term from the pointer,
# α·(M_{t+1} − 1), in place of α·h* (the server's `progress_from: pointer`; docs/rl.md, "The
# pointer's detours"). Under α·h* the gain of a frame comes where h* switches, often before the
# frame is reached, so the unlock itself lowered r_t on 4 of 7 of drawer-open's expert unlocks
# and 7 of 7 of door-open's; the agents stalled 5.0–6.4 cm from ŝ_{M−1}, just outside the reach.
# From the pointer the step that reaches a frame is paid α ≥ θ, more than r_dist can lose.
run:
  utd: 4.0
  eval_trace: true
  oracle_dist_to: farthest
  oracle_final: object
  oracle_alpha: 0.6
  oracle_final_weight: 4.8
  oracle_progress_from: pointer
  reward_scale: 0.25
sac:
  critic_layer_norm: true
  actor_update_every: 2
  target_entropy: -2.0
