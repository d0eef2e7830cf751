# The default RL config (clients/rl/config/default.yaml) with every evaluation traced step by
# step into each run's traces/ (docs/rl.md, "Traces"). Every other key keeps its default.
run:
  eval_trace: true
