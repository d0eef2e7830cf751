# The margin-0.08 cell of the three tasks where the agents parked (docs/rl.md, "The margin and
# the progress feature on the other three tasks"), the reward now from the close view alone
# (docs/rl.md, "Which view the parked pose fools"). Model v2, 5-step plans:
#   OMP_NUM_THREADS=1 build/bin/tevir-rl study --plan docs/rl/study-v2-close-view.yaml \
#       --config docs/rl/eval-trace.yaml --server-config docs/rl/server-margin-0.08-close.yaml \
#       --out docs/rl-v2-close-view --parallel 2
steps: 50000
cells:
  - {tasks: [door-open, drawer-open, window-close], mode: tevir, seeds: [1, 2], progress_feature: true}
