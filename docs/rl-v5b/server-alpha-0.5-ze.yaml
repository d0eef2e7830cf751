# docs/rl-v5b/server-alpha-0.5.yaml with the autoencoder's latents before quantisation
# (`encoder.continuous`, docs/model.md, "Unquantised latents"): observations are z_e, every
# plan frame stays a codebook latent (the first is snapped). θ for the four RL tasks from
# `tevir-train calibrate --bundle /tmp/v5-bundle --out C --first-seed 0 --episodes 20
# --data W/dataset --tasks window-close,button-press,drawer-open,door-open --continuous`;
# α = 0.5 on window-close, as in the other v5b configs.
server_id: tevir-v5b-alpha-0.5-ze
dds:
  domain_id: 0
  interface: lo        # loopback only; name a real interface to serve a network
views: [left, top, close]
image: {width: 64, height: 64}
bundle: /tmp/v5-bundle
encoder: {kind: vq, continuous: true}
plan_source:
  kind: diffusion
  horizon: 8
  ddim_steps: 20       # the bundle's manifest; v3's 5-step plans lost the hand (docs/model.md, "Model v3")
workers: 2
limits:
  max_episodes: 256
  task_wait_s: 5.0     # a plan takes ~0.3 s; observations that arrive first wait in order
  idle_timeout_s: 60
heartbeat_s: 1.0
log_level: info
# θ per task from /tmp/cal-v5/tasks.yaml
tasks:
  window-close: {alpha: 0.5, theta: 0.5455, theta_frames: [0.7718, 0.7718, 0.7537, 0.7398, 0.7577, 0.7629, 0.7141, 0.5455]}
  button-press: {theta: 0.5930, theta_frames: [0.7079, 0.7079, 0.6858, 0.7009, 0.7046, 0.6903, 0.7012, 0.5977]}
  drawer-open: {theta: 0.5156, theta_frames: [0.7438, 0.7438, 0.7324, 0.7322, 0.7433, 0.7365, 0.6693, 0.5220]}
  door-open: {theta: 0.5640, theta_frames: [0.7235, 0.7235, 0.7153, 0.7287, 0.7122, 0.7511, 0.7166, 0.5640]}
