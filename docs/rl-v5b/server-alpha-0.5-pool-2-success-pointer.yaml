# docs/rl-v5b/server-alpha-0.5-pool-2-success.yaml with r_prog counting the frames reached
# (`progress_from: pointer`, docs/reward.md): α·(M_{t+1} − 1) in place of α·h*, on the four RL
# tasks. docs/rl.md, "Progress from the pointer".
server_id: tevir-v5b-alpha-0.5-pool-2-success-pointer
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
  button-press: {alpha: 0.5, progress_from: pointer, theta: 0.8027, theta_frames: [0.9318, 0.9318, 0.9264, 0.9213, 0.9245, 0.9035, 0.9065, 0.8027], success_theta: 0.7060, projection: /tmp/pool/pool-2.proj}
  button-press-topdown: {theta: 0.6878, theta_frames: [0.8957, 0.8957, 0.9156, 0.8665, 0.8691, 0.8626, 0.8325, 0.6878]}
  coffee-button: {theta: 0.8055, theta_frames: [0.9515, 0.9515, 0.9368, 0.9167, 0.9186, 0.9135, 0.8646, 0.8114]}
  desk-a-button-press-topdown: {theta: 0.8012, theta_frames: [0.9441, 0.9441, 0.9239, 0.9307, 0.8959, 0.9215, 0.9016, 0.8012]}
  desk-a-drawer-open: {theta: 0.8100, theta_frames: [0.9544, 0.9544, 0.9377, 0.9303, 0.9403, 0.9431, 0.9349, 0.8100]}
  desk-a-window-close: {theta: 0.7219, theta_frames: [0.9332, 0.9332, 0.9299, 0.9085, 0.8911, 0.9040, 0.8614, 0.7267]}
  desk-b-button-press: {theta: 0.8555, theta_frames: [0.9744, 0.9744, 0.9544, 0.9549, 0.9416, 0.9361, 0.9314, 0.8623]}
  desk-b-drawer-close: {theta: 0.7262, theta_frames: [0.9491, 0.9491, 0.9550, 0.9523, 0.9568, 0.9514, 0.8733, 0.7336]}
  desk-b-window-open: {theta: 0.7243, theta_frames: [0.9547, 0.9547, 0.9386, 0.9495, 0.9254, 0.9480, 0.9005, 0.7278]}
  door-close: {theta: 0.6742, theta_frames: [0.9752, 0.9752, 0.9686, 0.9576, 0.9565, 0.9144, 0.8503, 0.6969]}
  door-open: {alpha: 0.5, progress_from: pointer, theta: 0.8148, theta_frames: [0.9437, 0.9437, 0.9373, 0.9461, 0.9392, 0.9314, 0.9291, 0.8173], success_theta: 0.7335, projection: /tmp/pool/pool-2.proj}
  drawer-close: {theta: 0.7062, theta_frames: [0.9333, 0.9333, 0.9217, 0.9021, 0.8988, 0.8581, 0.8314, 0.7070]}
  drawer-open: {alpha: 0.5, progress_from: pointer, theta: 0.8362, theta_frames: [0.9259, 0.9259, 0.9417, 0.9344, 0.9434, 0.9160, 0.8978, 0.8408], success_theta: 0.6640, projection: /tmp/pool/pool-2.proj}
  handle-press: {theta: 0.7386, theta_frames: [0.9102, 0.9102, 0.8830, 0.8994, 0.8717, 0.8419, 0.8279, 0.7434]}
  handle-press-side: {theta: 0.7858, theta_frames: [0.9331, 0.9331, 0.9215, 0.9253, 0.9068, 0.8940, 0.8476, 0.7876]}
  window-close: {alpha: 0.5, progress_from: pointer, theta: 0.8095, theta_frames: [0.9477, 0.9477, 0.9466, 0.9078, 0.9154, 0.9208, 0.9052, 0.8119], success_theta: 0.6619, projection: /tmp/pool/pool-2.proj}
  window-open: {theta: 0.6662, theta_frames: [0.9217, 0.9217, 0.9123, 0.8700, 0.8867, 0.8840, 0.7865, 0.6680]}
