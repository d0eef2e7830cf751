# The best button-press cell so far (θ_h with a reach margin of 0.08, the progress feature M/H,
# 4 of 6 seeds press) on the study's other three tasks, model v2, 5-step plans (docs/rl.md, "The
# margin and the progress feature on the other three tasks"):
#   OMP_NUM_THREADS=1 build/bin/tevir-rl study --plan docs/rl/study-v2-margin-feature.yaml \
#       --config docs/rl/eval-trace.yaml --server-config docs/rl/server-margin-0.08.yaml \
#       --out docs/rl-v2-margin-feature --parallel 2
steps: 50000
cells:
  - {tasks: [drawer-open, window-close, door-open], mode: tevir, seeds: [1, 2], progress_feature: true}
