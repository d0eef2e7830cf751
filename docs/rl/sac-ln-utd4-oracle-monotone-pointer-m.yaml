# docs/rl/sac-ln-utd4-oracle-monotone-pointer.yaml with the progress feature: the agent's state
# carries the oracle's own pointer M/H after each step (docs/rl.md, "Where the monotone form's
# agents stop"). The oracle's reward depends on M, which the state alone does not show: the same
# hand pose is paid α·(M − 1) for whichever frames the path to it passed.
run:
  utd: 4.0
  eval_trace: true
  progress_feature: true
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
