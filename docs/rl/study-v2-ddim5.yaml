# button-press, the task v1 learned (0.97) and model v2 lost (0.00), rerun with the server's
# current default config: the same bundle, plans sampled with 5 DDIM steps instead of 20
# (issue 17; docs/model.md, "Sampler steps"), which brought the unlock time error of a 4-task
# subset from 0.397 to 0.203 (docs/rl.md, "The study on model v2, 5-step plans"):
#   build/bin/tevir-rl study --plan docs/rl/study-v2-ddim5.yaml --out docs/rl-v2-ddim5
steps: 50000
cells:
  - {tasks: [button-press], mode: tevir, seeds: [1, 2, 3]}
