# docs/rl/sac-ln-utd4-oracle-monotone-pointer-m.yaml (r_prog from the pointer, the oracle's M in
# the agent's state) with the object test of docs/rl/sac-ln-utd4-oracle-monotone-fraction.yaml:
# within a quarter of the object's travel in the plan in place of a fixed 5 cm. The two changes
# that each gave a task 1.0 (drawer-open, button-press), tried together on button-press and
# window-close (docs/rl.md, "Where the monotone form's agents stop", its last table).
run:
  utd: 4.0
  eval_trace: true
  progress_feature: true
  oracle_dist_to: farthest
  oracle_final: object
  oracle_final_fraction: 0.25
  oracle_alpha: 0.6
  oracle_final_weight: 4.8
  oracle_progress_from: pointer
  reward_scale: 0.25
sac:
  critic_layer_norm: true
  actor_update_every: 2
  target_entropy: -2.0
