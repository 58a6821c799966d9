# @package _global_
# CartPole's PPO settings, shared by PRO-RL and the baselines.
env:
  max_steps: 400             # twice the task's 200 (which validation and success keep)
collector:
  total_frames: 160000
loss:
  clip_epsilon: 0.1
  ppo_epochs: 5
  mini_batch_size: 800
  entropy_coeff: 0.03
