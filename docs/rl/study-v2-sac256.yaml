# Does a stronger agent lift the hand-written reference where the default SAC fails at 100k?
# (docs/rl.md, "A stronger agent on the reference"):
#   OMP_NUM_THREADS=1 build/bin/tevir-rl study --plan docs/rl/study-v2-sac256.yaml \
#       --config docs/rl/sac-256-utd1.yaml --out docs/rl-v2-sac256 --parallel 2
steps: 100000
cells:
  - {tasks: [drawer-open, window-close], mode: shaped, seeds: [1]}
