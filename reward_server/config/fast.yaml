# tevir-server config for the shipped default model with its fast encoder (docs/model.md,
# "Fast encoder"): observations are encoded by the encoder distilled from the bundle's VQ
# autoencoder, 3.4 times cheaper, and θ are calibrated for its latents. Otherwise as
# default.yaml. Every key is described in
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
# θ per task for models/default's fast encoder from `build/bin/tevir-train calibrate --bundle
# models/default --out DIR --first-seed 0 --episodes 20 --ddim-steps 5 --fast-encoder`
# (training seeds; docs/model.md,
# "Calibrating θ"). theta_frames are the per-frame thresholds θ_h (docs/reward.md): frame h + 1
# unlocks once σ(z_t, ẑ_h) >= θ_h, and θ_7 gates the success term; theta is the one-θ rule's
# value, used only where a frame has no θ_h. View weights are equal: the paper's weights were
# tuned for another encoder, and the calibration assumes equal weights.
tasks:
  button-press: {theta: 0.8827, theta_frames: [0.9720, 0.9720, 0.9568, 0.9618, 0.9613, 0.9638, 0.9516, 0.8838], weights: {left: 1, top: 1, close: 1}}
  button-press-topdown: {theta: 0.9116, theta_frames: [0.9628, 0.9628, 0.9707, 0.9727, 0.9729, 0.9753, 0.9669, 0.9123], weights: {left: 1, top: 1, close: 1}}
  coffee-button: {theta: 0.9076, theta_frames: [0.9793, 0.9793, 0.9753, 0.9733, 0.9707, 0.9670, 0.9701, 0.9079], weights: {left: 1, top: 1, close: 1}}
  desk-a-button-press-topdown: {theta: 0.9018, theta_frames: [0.9687, 0.9687, 0.9682, 0.9722, 0.9735, 0.9652, 0.9666, 0.9038], weights: {left: 1, top: 1, close: 1}}
  desk-a-drawer-open: {theta: 0.8828, theta_frames: [0.9708, 0.9708, 0.9740, 0.9716, 0.9724, 0.9704, 0.9741, 0.8828], weights: {left: 1, top: 1, close: 1}}
  desk-a-window-close: {theta: 0.8703, theta_frames: [0.9708, 0.9708, 0.9715, 0.9612, 0.9619, 0.9639, 0.9601, 0.8703], weights: {left: 1, top: 1, close: 1}}
  desk-b-button-press: {theta: 0.9043, theta_frames: [0.9683, 0.9683, 0.9752, 0.9746, 0.9741, 0.9647, 0.9518, 0.9082], weights: {left: 1, top: 1, close: 1}}
  desk-b-drawer-close: {theta: 0.8765, theta_frames: [0.9751, 0.9751, 0.9763, 0.9762, 0.9786, 0.9631, 0.9644, 0.8785], weights: {left: 1, top: 1, close: 1}}
  desk-b-window-open: {theta: 0.8548, theta_frames: [0.9788, 0.9788, 0.9743, 0.9783, 0.9744, 0.9651, 0.9658, 0.8548], weights: {left: 1, top: 1, close: 1}}
  door-close: {theta: 0.8383, theta_frames: [0.9871, 0.9871, 0.9816, 0.9809, 0.9746, 0.9284, 0.9169, 0.8432], weights: {left: 1, top: 1, close: 1}}
  door-open: {theta: 0.8410, theta_frames: [0.9697, 0.9697, 0.9630, 0.9628, 0.9640, 0.9566, 0.9475, 0.8428], weights: {left: 1, top: 1, close: 1}}
  drawer-close: {theta: 0.8666, theta_frames: [0.9696, 0.9696, 0.9711, 0.9558, 0.9500, 0.9620, 0.9484, 0.8669], weights: {left: 1, top: 1, close: 1}}
  drawer-open: {theta: 0.8312, theta_frames: [0.9556, 0.9556, 0.9652, 0.9601, 0.9648, 0.9562, 0.9577, 0.8312], weights: {left: 1, top: 1, close: 1}}
  handle-press: {theta: 0.9012, theta_frames: [0.9730, 0.9730, 0.9647, 0.9649, 0.9561, 0.9599, 0.9466, 0.9014], weights: {left: 1, top: 1, close: 1}}
  handle-press-side: {theta: 0.9008, theta_frames: [0.9633, 0.9633, 0.9732, 0.9671, 0.9632, 0.9592, 0.9594, 0.9008], weights: {left: 1, top: 1, close: 1}}
  window-close: {theta: 0.8317, theta_frames: [0.9629, 0.9629, 0.9715, 0.9666, 0.9612, 0.9587, 0.9627, 0.8317], weights: {left: 1, top: 1, close: 1}}
  window-open: {theta: 0.8696, theta_frames: [0.9637, 0.9637, 0.9608, 0.9529, 0.9383, 0.9518, 0.9392, 0.8733], weights: {left: 1, top: 1, close: 1}}
