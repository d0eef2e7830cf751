# docs/rl/sac-ln-utd4.yaml with the progress feature: the agent's state carries the server's
# pointer M/H after each step, which the reward of `progress_from: pointer` depends on and the
# state alone does not show (docs/rl.md, "The monotone form on the shipped bundle").
run:
  utd: 4.0
  eval_trace: true
  progress_feature: true
sac:
  critic_layer_norm: true
  actor_update_every: 2
  target_entropy: -2.0
