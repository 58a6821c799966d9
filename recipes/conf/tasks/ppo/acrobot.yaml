# @package _global_
# Acrobot's PPO settings, shared by PRO-RL and the baselines.
env:
  max_steps: 500             # gymnasium's Acrobot-v1 limit
