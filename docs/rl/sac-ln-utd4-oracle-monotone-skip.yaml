# docs/rl/sac-ln-utd4-oracle-monotone.yaml's form, with the pointer free to pass frames
# (docs/rl.md, "The pointer's detours"): reaching any later key frame j sets M = j + 2, where
# the paper's rule unlocks only through ŝ_{M−1}. Under the monotone form the agents stalled
# 5–10 cm from the top of the scripted expert's lift (drawer-open, door-open, window-close
# seed 2): a corner they cut, a frame the paper's pointer insists on.
run:
  utd: 4.0
  eval_trace: true
  oracle_dist_to: farthest
  oracle_final: object
  oracle_alpha: 0.6
  oracle_final_weight: 4.8
  oracle_skip: 7
  reward_scale: 0.25
sac:
  critic_layer_norm: true
  actor_update_every: 2
  target_entropy: -2.0
