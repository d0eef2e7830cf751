# button-press with the reward of docs/rl/study-v2-centred-alpha.yaml (centred latents, θ_h
# calibrated centred with a reach margin of 0.05, α = 0.5, the progress feature on), 100k env
# steps (docs/rl.md, "Centred latents"):
#   OMP_NUM_THREADS=1 build/bin/tevir-rl study --plan docs/rl/study-v2-centred-alpha-bp.yaml \
#       --config docs/rl/eval-trace.yaml --server-config docs/rl/server-centred-0.05-alpha-0.5.yaml \
#       --out docs/rl-v2-centred-alpha-bp --parallel 2
steps: 100000
cells:
  - {tasks: [button-press], mode: tevir, seeds: [1, 2], progress_feature: true}
