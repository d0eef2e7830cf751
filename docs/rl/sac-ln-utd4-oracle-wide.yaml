# docs/rl/sac-ln-utd4.yaml's agent with a wider state-oracle kernel (docs/rl.md, "TeViR's
# equations on the simulator's state"): σ = exp(−d / 0.5 m), so σ spans about 0.8–1 over the
# workspace, as the image latents' cosines do, and a key frame is reached within 5 cm
# (θ = exp(−0.1) = 0.905). Only --mode state-oracle reads the oracle keys.
run:
  utd: 4.0
  eval_trace: true
  oracle_length_m: 0.5
  oracle_reach_m: 0.05
sac:
  critic_layer_norm: true
  actor_update_every: 2
  target_entropy: -2.0
