# The RL study of docs/rl.md: `build/bin/tevir-rl study --plan docs/rl/study.yaml --out docs/rl`
# Cells run in this order (the first seed of every task and mode first, so that a study cut
# short still compares the modes); running the command again goes on where it stopped.
steps: 50000
cells:
  - {tasks: [drawer-open, button-press, window-close, door-open], mode: tevir, seeds: [1]}
  - {tasks: [drawer-open, button-press, window-close, door-open], mode: shaped, seeds: [1]}
  - {tasks: [drawer-open, button-press, window-close, door-open], mode: sparse, seeds: [1]}
  - {tasks: [drawer-open, button-press, window-close, door-open], mode: tevir, seeds: [2]}
  - {tasks: [drawer-open, button-press, window-close, door-open], mode: shaped, seeds: [2]}
  - {tasks: [drawer-open, button-press, window-close, door-open], mode: sparse, seeds: [2]}
  - {tasks: [drawer-open, button-press, window-close, door-open], mode: tevir, seeds: [3]}
  - {tasks: [window-close, button-press], mode: tevir+, seeds: [1, 2]}
  - {tasks: [window-close], mode: tevir, progress_feature: true, seeds: [1, 2, 3]}
  - {tasks: [window-close], mode: no-dist, seeds: [1, 2]}
  - {tasks: [window-close], mode: no-prog, seeds: [1, 2]}
  - {tasks: [window-close], mode: tevir, beta: 0.05, seeds: [1, 2]}
  - {tasks: [window-close], mode: tevir, normalize_reward: true, seeds: [1, 2]}
