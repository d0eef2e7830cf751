# `tevir` scored by the top view alone with θ_h calibrated for that weighting
# (docs/rl/server-view-top-cal.yaml), on the high update-to-data agent (docs/rl.md, "One view,
# calibrated for it"):
#   OMP_NUM_THREADS=1 build/bin/tevir-rl study --plan docs/rl/study-v2-top-cal.yaml \
#       --config docs/rl/sac-ln-utd4.yaml --server-config docs/rl/server-view-top-cal.yaml \
#       --out docs/rl-v2-top-cal --parallel 2
steps: 100000
cells:
  - {tasks: [button-press], mode: tevir, seeds: [1, 2]}
  - {tasks: [window-close], mode: tevir, seeds: [1, 2]}
  - {tasks: [drawer-open], mode: tevir, seeds: [1]}
  - {tasks: [door-open], mode: tevir, seeds: [1]}
  # TeViR+ (the environment's success replaces the final-frame indicator) on the same reward:
  # the test a hand's pose passed is gone, the route's pay stays.
  - {tasks: [button-press], mode: tevir+, seeds: [1]}
  - {tasks: [window-close], mode: tevir+, seeds: [1]}
