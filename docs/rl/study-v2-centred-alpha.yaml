# The cells of docs/rl/study-v2-centred.yaml with α = 0.5 (docs/rl.md, "Centred latents").
#   OMP_NUM_THREADS=1 build/bin/tevir-rl study --plan docs/rl/study-v2-centred-alpha.yaml \
#       --config docs/rl/eval-trace.yaml --server-config docs/rl/server-centred-0.05-alpha-0.5.yaml \
#       --out docs/rl-v2-centred-alpha --parallel 2
steps: 50000
cells:
  - {tasks: [drawer-open, window-close, button-press, door-open], mode: tevir, seeds: [1], progress_feature: true}
