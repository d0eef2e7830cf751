# A stronger SAC than the default (clients/rl/config/default.yaml): 2 × 256 units and one update
# per env step, at batch 128. On the AMD EPYC VM an update costs 5.0 ms (`tevir-rl bench-learner
# --hidden 256 --batch 128`), so a 100k run spends about 8 min in the learner (docs/rl.md, "A
# stronger agent on the reference"). Every other key keeps its default.
run:
  utd: 1.0
sac:
  hidden: 256
