# @package _global_
# InvertedPendulum-v5's PPO settings, shared by PRO-RL and the baselines.
policy:
  kind: history              # the last 8 steps: a memoryless MLP cannot tell a 1 kg cart from an 11 kg one
env:
  max_steps: 1000            # gymnasium's limit, and the task's horizon (success: no termination in it)
collector:
  frames_per_batch: 12800    # 100 steps of each of the 128 envs
