# docs/rl-v5b/server-alpha-0.5.yaml with window-close's latents average-pooled over 4x4 cells of
# the 8x8 grid before every cosine (`projection:`, docs/reward.md; docs/rl.md, "Pooled latents").
# The file: `scripts/make-pool-projection --pool 4 --out /tmp/pool/pool-4.proj`; window-close's
# θ from `tevir-train calibrate --bundle /tmp/v5-bundle --out C --first-seed 0 --episodes 20
# --data W/dataset --tasks window-close --projection /tmp/pool/pool-4.proj`; α = 0.5 as before.
server_id: tevir-v5b-alpha-0.5-pool-4
dds:
  domain_id: 0
  interface: lo        # loopback only; name a real interface to serve a network
views: [left, top, close]
image: {width: 64, height: 64}
bundle: /tmp/v5-bundle
encoder: {kind: vq}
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
  button-press: {theta: 0.7032, theta_frames: [0.9058, 0.9058, 0.8713, 0.8733, 0.8844, 0.8796, 0.8389, 0.7060]}
  button-press-topdown: {theta: 0.6878, theta_frames: [0.8957, 0.8957, 0.9156, 0.8665, 0.8691, 0.8626, 0.8325, 0.6878]}
  coffee-button: {theta: 0.8055, theta_frames: [0.9515, 0.9515, 0.9368, 0.9167, 0.9186, 0.9135, 0.8646, 0.8114]}
  desk-a-button-press-topdown: {theta: 0.8012, theta_frames: [0.9441, 0.9441, 0.9239, 0.9307, 0.8959, 0.9215, 0.9016, 0.8012]}
  desk-a-drawer-open: {theta: 0.8100, theta_frames: [0.9544, 0.9544, 0.9377, 0.9303, 0.9403, 0.9431, 0.9349, 0.8100]}
  desk-a-window-close: {theta: 0.7219, theta_frames: [0.9332, 0.9332, 0.9299, 0.9085, 0.8911, 0.9040, 0.8614, 0.7267]}
  desk-b-button-press: {theta: 0.8555, theta_frames: [0.9744, 0.9744, 0.9544, 0.9549, 0.9416, 0.9361, 0.9314, 0.8623]}
  desk-b-drawer-close: {theta: 0.7262, theta_frames: [0.9491, 0.9491, 0.9550, 0.9523, 0.9568, 0.9514, 0.8733, 0.7336]}
  desk-b-window-open: {theta: 0.7243, theta_frames: [0.9547, 0.9547, 0.9386, 0.9495, 0.9254, 0.9480, 0.9005, 0.7278]}
  door-close: {theta: 0.6742, theta_frames: [0.9752, 0.9752, 0.9686, 0.9576, 0.9565, 0.9144, 0.8503, 0.6969]}
  door-open: {theta: 0.7255, theta_frames: [0.9263, 0.9263, 0.9296, 0.9176, 0.9049, 0.8611, 0.8886, 0.7335]}
  drawer-close: {theta: 0.7062, theta_frames: [0.9333, 0.9333, 0.9217, 0.9021, 0.8988, 0.8581, 0.8314, 0.7070]}
  drawer-open: {theta: 0.6558, theta_frames: [0.9056, 0.9056, 0.8997, 0.9228, 0.9142, 0.9145, 0.8436, 0.6640]}
  handle-press: {theta: 0.7386, theta_frames: [0.9102, 0.9102, 0.8830, 0.8994, 0.8717, 0.8419, 0.8279, 0.7434]}
  handle-press-side: {theta: 0.7858, theta_frames: [0.9331, 0.9331, 0.9215, 0.9253, 0.9068, 0.8940, 0.8476, 0.7876]}
  window-close: {alpha: 0.5, theta: 0.7924, theta_frames: [0.9498, 0.9498, 0.9520, 0.9452, 0.9246, 0.9102, 0.9109, 0.7972], projection: /tmp/pool/pool-4.proj}
  window-open: {theta: 0.6662, theta_frames: [0.9217, 0.9217, 0.9123, 0.8700, 0.8867, 0.8840, 0.7865, 0.6680]}
