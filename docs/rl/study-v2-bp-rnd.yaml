# button-press on model v2 (5-step plans) with the paper's exploration term: RND with β = 0.05,
# on two seeds, every evaluation traced. The traces of docs/rl-v2-bp show the agents holding
# the start line at frame 3's height, within 0.01 of θ_3, and never moving toward the button
# (docs/rl.md, "button-press: what the traces show"); RND pays for states not seen before:
#   OMP_NUM_THREADS=1 build/bin/tevir-rl study --plan docs/rl/study-v2-bp-rnd.yaml \
#       --config docs/rl/eval-trace.yaml --out docs/rl-v2-bp-rnd
steps: 50000
cells:
  - {tasks: [button-press], mode: tevir, seeds: [1, 2], beta: 0.05}
