# The four tasks with the reward on latents centred on the plan's mean (docs/rl.md, "Centred
# latents"), θ_h calibrated centred with a reach margin of 0.05, the progress feature on, as in
# the margin and close-view cells. Model v2, 5-step plans:
#   OMP_NUM_THREADS=1 build/bin/tevir-rl study --plan docs/rl/study-v2-centred.yaml \
#       --config docs/rl/eval-trace.yaml --server-config docs/rl/server-centred-0.05.yaml \
#       --out docs/rl-v2-centred --parallel 2
steps: 50000
cells:
  - {tasks: [drawer-open, window-close, button-press, door-open], mode: tevir, seeds: [1], progress_feature: true}
