# The monotone form of docs/rl/sac-ln-utd4-oracle-monotone-pointer-m.yaml (the state oracle's
# form that taught drawer-open from scratch) on the shipped bundle's latents: on the four RL
# tasks r_prog counts the pointer (`progress_from: pointer`), r_dist is σ to the farthest
# unlocked frame (`dist_to: farthest`), σ on 2x2-pooled latents with their θ_h and the success
# term on the full grid (`success_theta`), equal view weights, as in
# docs/rl/server-v2-alpha-0.5-pool-2-success-equal.yaml. α is the paper's 1/H = 0.125: the
# oracle form's ratio of a step's full staircase to its success term (7α against 8α there, 7α
# = 0.875 against 1 here), and α above the range r_dist moves over on these latents (0.9–1.0),
# so that an unlock does not lower r_t. The agent sees the server's M
# (docs/rl/sac-ln-utd4-feature.yaml). docs/rl.md, "The monotone form on the shipped bundle".
server_id: tevir-v2-pool-2-success-pointer-farthest-equal
dds:
  domain_id: 0
  interface: lo        # loopback only; name a real interface to serve a network
views: [left, top, close]
image: {width: 64, height: 64}
bundle: ../../models/default
encoder: {kind: vq}
plan_source:
  kind: diffusion
  horizon: 8
  ddim_steps: 5        # the bundle's manifest says 20; 5 plans as well in a quarter of the
                       # time (docs/model.md, "Sampler steps")
workers: 2
limits:
  max_episodes: 256
  task_wait_s: 5.0     # a plan takes ~0.3 s; observations that arrive first wait in order
  idle_timeout_s: 60
heartbeat_s: 1.0
log_level: info
# The four RL tasks: pooled θ_h and success_theta as in the header. The others, as shipped:
# θ per task for models/default (model v2) from `build/bin/tevir-train calibrate --bundle
# models/default --out DIR --first-seed 0 --episodes 20` (training seeds; docs/model.md,
# "Calibrating θ"). theta_frames are the per-frame thresholds θ_h (docs/reward.md): frame h + 1
# unlocks once σ(z_t, ẑ_h) >= θ_h, and θ_7 gates the success term; theta is the one-θ rule's
# value, used only where a frame has no θ_h. View weights are equal: the paper's weights were
# tuned for another encoder, and the calibration assumes equal weights.
tasks:
  button-press: {alpha: 0.125, theta: 0.9464, theta_frames: [0.9838, 0.9838, 0.9863, 0.9809, 0.9802, 0.9866, 0.9840, 0.9472], success_theta: 0.8891, projection: /tmp/pool/pool-2.proj, weights: {left: 1, top: 1, close: 1}, progress_from: pointer, dist_to: farthest}
  button-press-topdown: {theta: 0.9089, theta_frames: [0.9624, 0.9624, 0.9699, 0.9689, 0.9736, 0.9745, 0.9659, 0.9090], weights: {left: 1, top: 1, close: 1}}
  coffee-button: {theta: 0.9074, theta_frames: [0.9817, 0.9817, 0.9775, 0.9725, 0.9709, 0.9693, 0.9699, 0.9076], weights: {left: 1, top: 1, close: 1}}
  desk-a-button-press-topdown: {theta: 0.9024, theta_frames: [0.9733, 0.9733, 0.9713, 0.9753, 0.9776, 0.9668, 0.9670, 0.9039], weights: {left: 1, top: 1, close: 1}}
  desk-a-drawer-open: {theta: 0.8889, theta_frames: [0.9752, 0.9752, 0.9765, 0.9725, 0.9730, 0.9749, 0.9745, 0.8889], weights: {left: 1, top: 1, close: 1}}
  desk-a-window-close: {theta: 0.8713, theta_frames: [0.9781, 0.9781, 0.9759, 0.9660, 0.9689, 0.9699, 0.9639, 0.8713], weights: {left: 1, top: 1, close: 1}}
  desk-b-button-press: {theta: 0.9057, theta_frames: [0.9800, 0.9800, 0.9849, 0.9822, 0.9798, 0.9685, 0.9548, 0.9079], weights: {left: 1, top: 1, close: 1}}
  desk-b-drawer-close: {theta: 0.8787, theta_frames: [0.9820, 0.9820, 0.9852, 0.9846, 0.9810, 0.9659, 0.9711, 0.8794], weights: {left: 1, top: 1, close: 1}}
  desk-b-window-open: {theta: 0.8562, theta_frames: [0.9780, 0.9780, 0.9789, 0.9827, 0.9792, 0.9708, 0.9658, 0.8562], weights: {left: 1, top: 1, close: 1}}
  door-close: {theta: 0.8319, theta_frames: [0.9844, 0.9844, 0.9854, 0.9806, 0.9758, 0.9254, 0.9251, 0.8388], weights: {left: 1, top: 1, close: 1}}
  door-open: {alpha: 0.125, theta: 0.9254, theta_frames: [0.9894, 0.9894, 0.9885, 0.9848, 0.9858, 0.9827, 0.9793, 0.9259], success_theta: 0.8405, projection: /tmp/pool/pool-2.proj, weights: {left: 1, top: 1, close: 1}, progress_from: pointer, dist_to: farthest}
  drawer-close: {theta: 0.8725, theta_frames: [0.9791, 0.9791, 0.9723, 0.9655, 0.9575, 0.9671, 0.9622, 0.8734], weights: {left: 1, top: 1, close: 1}}
  drawer-open: {alpha: 0.125, theta: 0.9500, theta_frames: [0.9874, 0.9874, 0.9873, 0.9834, 0.9862, 0.9849, 0.9810, 0.9500], success_theta: 0.8340, projection: /tmp/pool/pool-2.proj, weights: {left: 1, top: 1, close: 1}, progress_from: pointer, dist_to: farthest}
  handle-press: {theta: 0.9034, theta_frames: [0.9713, 0.9713, 0.9690, 0.9603, 0.9574, 0.9633, 0.9543, 0.9034], weights: {left: 1, top: 1, close: 1}}
  handle-press-side: {theta: 0.9098, theta_frames: [0.9751, 0.9751, 0.9761, 0.9669, 0.9696, 0.9680, 0.9527, 0.9112], weights: {left: 1, top: 1, close: 1}}
  window-close: {alpha: 0.125, theta: 0.9469, theta_frames: [0.9898, 0.9898, 0.9886, 0.9894, 0.9859, 0.9856, 0.9860, 0.9469], success_theta: 0.8328, projection: /tmp/pool/pool-2.proj, weights: {left: 1, top: 1, close: 1}, progress_from: pointer, dist_to: farthest}
  window-open: {theta: 0.8655, theta_frames: [0.9547, 0.9547, 0.9677, 0.9453, 0.9343, 0.9459, 0.9466, 0.8693], weights: {left: 1, top: 1, close: 1}}
