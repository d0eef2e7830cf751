# docs/rl/sac-ln-utd4.yaml's agent; for --mode state-oracle (docs/rl.md, "TeViR's equations on
# the simulator's state"), r_dist against the frame whose unlock comes next, ŝ_{M−1} (the
# server's `dist_to: farthest`, docs/reward.md), in place of ŝ_{h*}. Kernel as the default:
# σ = exp(−d / 0.1 m), a frame reached within 5 cm.
run:
  utd: 4.0
  eval_trace: true
  oracle_dist_to: farthest
sac:
  critic_layer_norm: true
  actor_update_every: 2
  target_entropy: -2.0
