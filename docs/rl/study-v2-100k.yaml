# The study's main grid at the issue's 100k env steps, on the shipped default config (model v2,
# 5-step plans, raw cosines; docs/rl.md, "The main cells at 100k env steps"). The worker now runs
# about 130 env steps/s per run with two side by side, so a 100k run takes about 14 min.
# Ordered so that a study cut short still compares the modes: seed 1 of tevir, shaped and
# sparse on each task first. The last five lines are the rest of the issue's study on this
# bundle at 100k (added after the 28 main runs had finished): tevir+ on two tasks, and on
# button-press, the one task tevir taught at 100k, the progress feature, the ablations no-dist
# and no-prog, and exploration on (β 0.05; β is 0 in the default config, so `tevir` itself is
# the no-expl ablation). It resumes where it stops:
#   OMP_NUM_THREADS=1 build/bin/tevir-rl study --plan docs/rl/study-v2-100k.yaml \
#       --config docs/rl/eval-trace.yaml --out docs/rl-v2-100k --parallel 2
steps: 100000
cells:
  - {tasks: [button-press, window-close], mode: tevir, seeds: [1]}
  - {tasks: [button-press, window-close], mode: shaped, seeds: [1]}
  - {tasks: [drawer-open, door-open], mode: tevir, seeds: [1]}
  - {tasks: [drawer-open, door-open], mode: shaped, seeds: [1]}
  - {tasks: [drawer-open, button-press, window-close, door-open], mode: sparse, seeds: [1]}
  - {tasks: [drawer-open, button-press, window-close, door-open], mode: tevir, seeds: [2, 3]}
  - {tasks: [drawer-open, button-press, window-close, door-open], mode: shaped, seeds: [2]}
  - {tasks: [drawer-open, button-press, window-close, door-open], mode: sparse, seeds: [2]}
  - {tasks: [button-press, window-close], mode: tevir+, seeds: [1, 2]}
  - {tasks: [button-press], mode: tevir, progress_feature: true, seeds: [1, 2]}
  - {tasks: [button-press], mode: no-dist, seeds: [1, 2]}
  - {tasks: [button-press], mode: no-prog, seeds: [1, 2]}
  - {tasks: [button-press], mode: tevir, beta: 0.05, seeds: [1, 2]}
