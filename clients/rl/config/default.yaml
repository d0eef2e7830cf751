# tevir-rl defaults (docs/rl.md explains each choice). Command-line flags override these.
run:
  task: drawer-open
  mode: tevir
  progress_feature: false # append M/H (the server's M; under state-oracle the oracle's own)
  horizon: 8
  beta: 0.0              # the server's RND weight β (0: RND halves the loop's speed, docs/rl.md)
  # mode state-oracle only (a diagnostic: TeViR's equations on the sim's state, docs/rl.md):
  oracle_length_m: 0.1   # σ = exp(−d / 0.1 m), d = hand distance + object distance
  oracle_reach_m: 0.05   # a key frame is reached within 5 cm (θ = exp(−0.5) = 0.607)
  oracle_alpha: 0.125    # the server's default α
  oracle_object: true
  oracle_dist_to: argmax # or farthest: r_dist against ŝ_{M−1} (docs/reward.md, dist_to)
  oracle_dist: true      # false: r_prog alone, the no-dist ablation on the oracle
  oracle_final: state    # or object: the final-frame test on the object alone, within oracle_reach_m
  oracle_final_weight: 1 # W of r_prog = α·h* + W·1[final] (the paper's 1)
  oracle_final_fraction: 0 # > 0 (with final object): within this fraction of the object's travel
  oracle_skip: 0         # frames the pointer may pass (0: only ŝ_{M−1} unlocks, the paper's rule)
  oracle_progress_from: argmax # or pointer: r_prog's first term α·(M_{t+1} − 1), not α·h*
  env_steps: 100000
  envs: 4                # sim, server and learner overlap across 4 environments
  max_episode_steps: 150 # Meta-World's episode length
  random_steps: 4000     # uniform actions before learning (≈ 27 episodes)
  utd: 0.5               # one update per two env steps: what two cores afford (docs/rl.md)
  batch_size: 128
  learner_slack_steps: 64
  sync_every_updates: 1
  reward_scale: 1.0
  normalize_reward: false
  eval_every: 10000
  eval_episodes: 10
  eval_first_seed: 5000
  eval_trace: false      # true: every evaluation step to OUT/traces/ (docs/rl.md, "Traces")
  seed: 1
  checkpoint_every: 10000
  checkpoint_replay: true
  sim_timeout_s: 30
  reward_timeout_s: 30
  server_wait_s: 120
  busy_retries: 20
sac:
  hidden: 128            # 256 costs 3.8x the learner time (tevir-rl bench-learner)
  layers: 2
  actor_lr: 3.0e-4
  critic_lr: 3.0e-4
  alpha_lr: 3.0e-4
  gamma: 0.99
  tau: 0.005
  init_alpha: 0.1
  actor_update_every: 1
  log_std_min: -5
  log_std_max: 2
  critic_layer_norm: false
  device: cpu
