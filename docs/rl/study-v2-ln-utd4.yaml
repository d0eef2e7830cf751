# Does a high update-to-data agent with LayerNorm critics lift the hand-written reference, and
# then tevir, where the default SAC fails at 100k? (docs/rl.md, "A high update-to-data agent"):
#   OMP_NUM_THREADS=1 build/bin/tevir-rl study --plan docs/rl/study-v2-ln-utd4.yaml \
#       --config docs/rl/sac-ln-utd4.yaml --out docs/rl-v2-ln-utd4 --parallel 2
steps: 100000
cells:
  - {tasks: [window-close], mode: shaped, seeds: [1]}
  - {tasks: [window-close], mode: tevir, seeds: [1]}
  - {tasks: [drawer-open], mode: shaped, seeds: [1]}
  - {tasks: [drawer-open], mode: tevir, seeds: [1]}
  - {tasks: [button-press], mode: shaped, seeds: [1]}
  - {tasks: [button-press], mode: tevir, seeds: [1]}
  - {tasks: [door-open], mode: shaped, seeds: [1]}
  - {tasks: [door-open], mode: tevir, seeds: [1]}
