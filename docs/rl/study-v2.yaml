# The RL study rerun on model v2 (docs/rl.md, "The study on model v2"):
#   build/bin/tevir-rl study --plan docs/rl/study-v2.yaml --out docs/rl-v2
# Only the cells whose reward comes from the bundle: shaped and sparse do not depend on it, and
# their v1 cells (docs/rl/study.md) stand. The first seed of every task runs first.
steps: 50000
cells:
  - {tasks: [drawer-open, button-press, window-close, door-open], mode: tevir, seeds: [1]}
  - {tasks: [drawer-open, button-press, window-close, door-open], mode: tevir, seeds: [2]}
  - {tasks: [drawer-open, button-press, window-close, door-open], mode: tevir, seeds: [3]}
  - {tasks: [window-close, button-press], mode: tevir+, seeds: [1, 2]}
