# docs/rl/sac-ln-utd4.yaml's agent; for --mode state-oracle (docs/rl.md, "TeViR's equations on
# the simulator's state"): r_dist against the frame whose unlock comes next, ŝ_{M−1} (the
# server's `dist_to: farthest`), and the final-frame test of r_prog on the object alone (the
# object within 5 cm of the final key state's object, wherever the hand is). The form that
# ranked every recorded success above every recorded parked path in the replays
# (docs/rl-state-oracle/score/). Kernel as the default: σ = exp(−d / 0.1 m), reached within 5 cm.
run:
  utd: 4.0
  eval_trace: true
  oracle_dist_to: farthest
  oracle_final: object
sac:
  critic_layer_norm: true
  actor_update_every: 2
  target_entropy: -2.0
