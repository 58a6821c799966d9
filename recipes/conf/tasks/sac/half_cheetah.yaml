# @package _global_
# SAC's own settings on HalfCheetah-v5.
env:
  max_steps: 1000            # gymnasium's limit, and the task's horizon
