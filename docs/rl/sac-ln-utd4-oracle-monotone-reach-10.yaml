# docs/rl/sac-ln-utd4-oracle-monotone.yaml's form with a key frame reached within 10 cm
# (θ = exp(−1) = 0.368) instead of 5: α 0.4 ≥ θ, W = α·H = 3.2, and the final-frame test on the
# object within 10 cm (on drawer-open: the drawer at least 6–7 cm open of its 16–17). It asks
# whether a wider basin per key frame lets the agent cross the valley between frames.
# reward_scale 0.35 brings the largest step (0.4·7 + 1 + 3.2 = 7) to 2.45.
run:
  utd: 4.0
  eval_trace: true
  oracle_dist_to: farthest
  oracle_final: object
  oracle_reach_m: 0.1
  oracle_alpha: 0.4
  oracle_final_weight: 3.2
  reward_scale: 0.35
sac:
  critic_layer_norm: true
  actor_update_every: 2
  target_entropy: -2.0
