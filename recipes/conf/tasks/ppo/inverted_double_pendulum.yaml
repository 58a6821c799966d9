# @package _global_
# InvertedDoublePendulum-v5's PPO settings, shared by PRO-RL and the baselines.
env:
  max_steps: 1000            # gymnasium's limit, and the task's horizon (success: no termination in it)
