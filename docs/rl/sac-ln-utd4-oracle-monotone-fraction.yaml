# docs/rl/sac-ln-utd4-oracle-monotone.yaml's form, with the object test's tolerance a quarter of
# the object's travel in the plan in place of a fixed 5 cm (docs/rl.md, "The pointer's
# detours"): the button travels 7.4–8.3 cm, so 1.9–2.1 cm, near Meta-World's own 2 cm rule;
# a fixed 5 cm paid a button pressed 3 of its 8 cm as fully as one pressed home.
run:
  utd: 4.0
  eval_trace: true
  oracle_dist_to: farthest
  oracle_final: object
  oracle_final_fraction: 0.25
  oracle_alpha: 0.6
  oracle_final_weight: 4.8
  reward_scale: 0.25
sac:
  critic_layer_norm: true
  actor_update_every: 2
  target_entropy: -2.0
