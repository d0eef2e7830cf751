# button-press on model v2 with 5-step plans again: three more seeds of `tevir` (4-6), and the
# progress feature M/H in the agent's input on seeds 1-3, every evaluation traced (docs/rl.md,
# "button-press: what the traces show"):
#   OMP_NUM_THREADS=1 build/bin/tevir-rl study --plan docs/rl/study-v2-bp.yaml \
#       --config docs/rl/eval-trace.yaml --out docs/rl-v2-bp
steps: 50000
cells:
  - {tasks: [button-press], mode: tevir, seeds: [4, 5, 6]}
  - {tasks: [button-press], mode: tevir, seeds: [1, 2, 3], progress_feature: true}
