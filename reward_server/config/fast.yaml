# tevir-server config for the shipped default model with its fast encoder (docs/model.md,
# "Fast encoder"): observations are encoded by the encoder distilled from the bundle's VQ
# autoencoder (16 channels, 11 times fewer FLOPs), and θ are calibrated for its latents. Otherwise
# as default.yaml, but for encode_batch. Every key is described in
# docs/operations.md; the bundle in docs/model.md.
server_id: tevir-fast
dds:
  domain_id: 0
  interface: lo        # loopback only; name a real interface to serve a network
views: [left, top, close]
image: {width: 64, height: 64}
bundle: ../../models/default
encoder: {kind: vq, fast: true}  # the bundle's fast encoder (docs/model.md, "Fast encoder")
plan_source:
  kind: diffusion
  horizon: 8
  ddim_steps: 5        # the bundle's manifest says 20; 5 plans as well in a quarter of the
                       # time (docs/model.md, "Sampler steps")
workers: 2
encode_batch: 8        # the fast encoder's small convolutions run faster in a pass over several
                       # observations: 1.04-1.11 times the steps/s at 8 workers (docs/BENCHMARKS.md,
                       # "Plans nobody reads")
limits:
  max_episodes: 256
  task_wait_s: 5.0     # a plan takes ~0.3 s; observations that arrive first wait in order
  idle_timeout_s: 60
heartbeat_s: 1.0
log_level: info
# θ per task for models/default's fast encoder (16 channels) from `build/bin/tevir-train
# calibrate --bundle models/default --out DIR --first-seed 0 --episodes 20 --ddim-steps 5
# --fast-encoder --data W/dataset`, W/dataset being what `tevir-train distill` collected
# (training seeds; docs/model.md, "Calibrating θ"). theta_frames are the per-frame thresholds θ_h
# (docs/reward.md): frame h + 1 unlocks once σ(z_t, ẑ_h) >= θ_h, and θ_7 gates the success term;
# theta is the one-θ rule's value, used only where a frame has no θ_h. View weights are equal:
# the paper's weights were tuned for another encoder, and the calibration assumes equal weights.
tasks:
  button-press: {theta: 0.8823, theta_frames: [0.9732, 0.9732, 0.9603, 0.9600, 0.9615, 0.9538, 0.9516, 0.8862], weights: {left: 1, top: 1, close: 1}}
  button-press-topdown: {theta: 0.9110, theta_frames: [0.9545, 0.9545, 0.9743, 0.9676, 0.9716, 0.9731, 0.9692, 0.9119], weights: {left: 1, top: 1, close: 1}}
  coffee-button: {theta: 0.9063, theta_frames: [0.9727, 0.9727, 0.9763, 0.9743, 0.9718, 0.9663, 0.9648, 0.9075], weights: {left: 1, top: 1, close: 1}}
  desk-a-button-press-topdown: {theta: 0.8979, theta_frames: [0.9666, 0.9666, 0.9678, 0.9745, 0.9749, 0.9711, 0.9696, 0.8989], weights: {left: 1, top: 1, close: 1}}
  desk-a-drawer-open: {theta: 0.8892, theta_frames: [0.9770, 0.9770, 0.9715, 0.9731, 0.9740, 0.9726, 0.9743, 0.8892], weights: {left: 1, top: 1, close: 1}}
  desk-a-window-close: {theta: 0.8788, theta_frames: [0.9740, 0.9740, 0.9698, 0.9594, 0.9629, 0.9657, 0.9633, 0.8795], weights: {left: 1, top: 1, close: 1}}
  desk-b-button-press: {theta: 0.9062, theta_frames: [0.9702, 0.9702, 0.9774, 0.9708, 0.9703, 0.9677, 0.9528, 0.9082], weights: {left: 1, top: 1, close: 1}}
  desk-b-drawer-close: {theta: 0.8707, theta_frames: [0.9742, 0.9742, 0.9743, 0.9735, 0.9747, 0.9561, 0.9659, 0.8717], weights: {left: 1, top: 1, close: 1}}
  desk-b-window-open: {theta: 0.8521, theta_frames: [0.9746, 0.9746, 0.9742, 0.9753, 0.9701, 0.9691, 0.9641, 0.8521], weights: {left: 1, top: 1, close: 1}}
  door-close: {theta: 0.8346, theta_frames: [0.9868, 0.9868, 0.9805, 0.9781, 0.9763, 0.9127, 0.9178, 0.8397], weights: {left: 1, top: 1, close: 1}}
  door-open: {theta: 0.8387, theta_frames: [0.9697, 0.9697, 0.9651, 0.9554, 0.9632, 0.9465, 0.9444, 0.8406], weights: {left: 1, top: 1, close: 1}}
  drawer-close: {theta: 0.8669, theta_frames: [0.9696, 0.9696, 0.9681, 0.9580, 0.9511, 0.9560, 0.9531, 0.8683], weights: {left: 1, top: 1, close: 1}}
  drawer-open: {theta: 0.8284, theta_frames: [0.9629, 0.9629, 0.9561, 0.9627, 0.9548, 0.9546, 0.9569, 0.8284], weights: {left: 1, top: 1, close: 1}}
  handle-press: {theta: 0.8949, theta_frames: [0.9673, 0.9673, 0.9348, 0.9467, 0.9450, 0.9626, 0.9414, 0.8985], weights: {left: 1, top: 1, close: 1}}
  handle-press-side: {theta: 0.9018, theta_frames: [0.9675, 0.9675, 0.9672, 0.9632, 0.9579, 0.9568, 0.9424, 0.9045], weights: {left: 1, top: 1, close: 1}}
  window-close: {theta: 0.8363, theta_frames: [0.9660, 0.9660, 0.9704, 0.9686, 0.9653, 0.9625, 0.9599, 0.8363], weights: {left: 1, top: 1, close: 1}}
  window-open: {theta: 0.8684, theta_frames: [0.9476, 0.9476, 0.9656, 0.9534, 0.9317, 0.9352, 0.9463, 0.8684], weights: {left: 1, top: 1, close: 1}}
