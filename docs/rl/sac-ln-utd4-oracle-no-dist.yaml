# docs/rl/sac-ln-utd4.yaml's agent; for --mode state-oracle (docs/rl.md, "TeViR's equations on
# the simulator's state"), the paper's no-dist ablation on the oracle: r_t = α·h* + the
# final-frame term, r_dist not paid. Kernel as the default: σ = exp(−d / 0.1 m), a frame
# reached within 5 cm.
run:
  utd: 4.0
  eval_trace: true
  oracle_dist: false
sac:
  critic_layer_norm: true
  actor_update_every: 2
  target_entropy: -2.0
