# The default RL config (clients/rl/config/default.yaml) with every evaluation traced and SAC's
# target entropy raised from −|A| = −4 to 0, so the actor keeps a wider exploration noise
# (docs/rl.md, "button-press: a wider exploration noise"). Every other key keeps its default.
run:
  eval_trace: true
sac:
  target_entropy: 0.0
