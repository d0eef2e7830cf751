# button-press on model v2 (5-step plans) with θ_0..θ_6 calibrated with a reach margin of 0.08
# (twice the step of docs/rl/study-v2-bp-margin.yaml's 0.04, whose cell with the progress feature
# pressed on 3 of 9 seeds), with the progress feature M/H (docs/rl.md, "button-press: a margin
# of 0.08"):
#   OMP_NUM_THREADS=1 build/bin/tevir-rl study --plan docs/rl/study-v2-bp-margin-0.08.yaml \
#       --config docs/rl/eval-trace.yaml --server-config docs/rl/server-bp-margin-0.08.yaml \
#       --out docs/rl-v2-bp-margin-0.08 --parallel 2
steps: 50000
cells:
  - {tasks: [button-press], mode: tevir, seeds: [1, 2, 3, 4, 5, 6], progress_feature: true}
