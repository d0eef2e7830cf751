# `tevir` on the four tasks with the pointer allowed to jump (docs/rl/server-unlock-ahead.yaml:
# the shipped config plus `unlock_ahead: true`; docs/rl.md, "Unlocking ahead"), at the issue's
# 100k env steps, the default agent, evaluations traced. Seed 1 of every task first, so that a
# study cut short still covers the four tasks:
#   OMP_NUM_THREADS=1 build/bin/tevir-rl study --plan docs/rl/study-v2-unlock-ahead.yaml \
#       --config docs/rl/eval-trace.yaml --server-config docs/rl/server-unlock-ahead.yaml \
#       --out docs/rl-v2-unlock-ahead --parallel 2
steps: 100000
cells:
  - {tasks: [drawer-open, button-press, window-close, door-open], mode: tevir, seeds: [1]}
  - {tasks: [drawer-open, button-press, window-close, door-open], mode: tevir, seeds: [2]}
