# button-press on model v2 (5-step plans) with θ_h calibrated with a reach margin of 0.04, so that
# poses near a key frame unlock the next one, without and with the progress feature M/H (docs/rl.md,
# "button-press with a wider margin"):
#   OMP_NUM_THREADS=1 build/bin/tevir-rl study --plan docs/rl/study-v2-bp-margin.yaml \
#       --config docs/rl/eval-trace.yaml --server-config docs/rl/server-bp-margin-0.04.yaml \
#       --out docs/rl-v2-bp-margin
steps: 50000
cells:
  - {tasks: [button-press], mode: tevir, seeds: [1, 2, 3, 4, 5, 6]}
  - {tasks: [button-press], mode: tevir, seeds: [1, 2, 3, 4, 5, 6, 7, 8, 9], progress_feature: true}
