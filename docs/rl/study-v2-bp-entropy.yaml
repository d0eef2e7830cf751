# button-press on model v2 (5-step plans), θ_h with a reach margin of 0.04 and the progress
# feature M/H (the best cell of docs/rl/study-v2-bp-margin.yaml, 3 of 9 press), with SAC's target
# entropy 0 instead of −4 (docs/rl.md, "button-press: a wider exploration noise"):
#   OMP_NUM_THREADS=1 build/bin/tevir-rl study --plan docs/rl/study-v2-bp-entropy.yaml \
#       --config docs/rl/eval-trace-entropy-0.yaml \
#       --server-config docs/rl/server-bp-margin-0.04.yaml --out docs/rl-v2-bp-entropy --parallel 2
steps: 50000
cells:
  - {tasks: [button-press], mode: tevir, seeds: [1, 2, 3, 4, 5, 6], progress_feature: true}
