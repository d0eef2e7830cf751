# docs/rl/sac-ln-utd4.yaml's agent; for --mode state-oracle (docs/rl.md, "A monotone form"):
# docs/rl/sac-ln-utd4-oracle-farthest-object.yaml's form (r_dist against ŝ_{M−1}, the
# final-frame test on the object alone) with α 0.6 ≥ θ = exp(−0.5) = 0.607 − σ to the next
# frame, so that an unlock never lowers the reward, and the final-frame term weighted
# W = α·H = 4.8, so that one step with the object at its goal outweighs any step short of it.
# reward_scale 0.25 brings the largest step (0.6·7 + 1 + 4.8 = 10) to 2.5, near the paper's
# form's 2.875 (α 0.125, W 1).
run:
  utd: 4.0
  eval_trace: true
  oracle_dist_to: farthest
  oracle_final: object
  oracle_alpha: 0.6
  oracle_final_weight: 4.8
  reward_scale: 0.25
sac:
  critic_layer_norm: true
  actor_update_every: 2
  target_entropy: -2.0
