# @package _global_
# PRO-RL's own settings on Pendulum.
compile: true                # the PPO losses through torch.compile (the baselines: false)
data:
  n: 2000
env:
  realization_spread: 0.1
