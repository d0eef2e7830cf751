# Four more seeds of the button-press cell of docs/rl/study-v2-bp-margin-0.08.yaml (margin 0.08,
# the progress feature; 4 of 6 seeds pressed), to see whether 4 of 6 holds (docs/rl.md,
# "button-press: a margin of 0.08"):
#   OMP_NUM_THREADS=1 build/bin/tevir-rl study --plan docs/rl/study-v2-bp-margin-0.08-more.yaml \
#       --config docs/rl/eval-trace.yaml --server-config docs/rl/server-bp-margin-0.08.yaml \
#       --out docs/rl-v2-bp-margin-0.08-more --parallel 2
steps: 50000
cells:
  - {tasks: [button-press], mode: tevir, seeds: [7, 8, 9, 10], progress_feature: true}
