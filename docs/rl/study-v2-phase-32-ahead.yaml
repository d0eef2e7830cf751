# `tevir` on the four tasks with the phase projection and the pointer allowed to jump
# (docs/rl/server-phase-32-ahead.yaml; docs/rl.md, "Unlocking ahead"), 100k env steps, the
# default agent, evaluations traced, one seed:
#   OMP_NUM_THREADS=1 build/bin/tevir-rl study --plan docs/rl/study-v2-phase-32-ahead.yaml \
#       --config docs/rl/eval-trace.yaml --server-config docs/rl/server-phase-32-ahead.yaml \
#       --out docs/rl-v2-phase-32-ahead --parallel 2
steps: 100000
cells:
  - {tasks: [drawer-open, button-press, window-close, door-open], mode: tevir, seeds: [1]}
