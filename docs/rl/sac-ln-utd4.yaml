# A sample-efficient SAC in the style of RLPD and DroQ (rl-anchors.md, "High update-to-data
# recipes"): LayerNorm after each critic hidden layer, 4 critic updates per env step, the actor
# and α on every second critic update (2 per env step), target entropy −|A|/2 = −2. Networks,
# batch and learning rates keep their defaults (clients/rl/config/default.yaml). Measured in
# docs/rl.md, "A high update-to-data agent".
run:
  utd: 4.0
  eval_trace: true
sac:
  critic_layer_norm: true
  actor_update_every: 2
  target_entropy: -2.0
