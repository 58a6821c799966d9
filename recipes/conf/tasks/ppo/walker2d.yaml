# @package _global_
# Walker2d-v5's PPO settings, shared by PRO-RL and the baselines
# (RRLS's 3-D set: world friction 0.1-4, torso 0.1-5 kg, thigh 0.1-6 kg).
env:
  num_envs: 64
  max_steps: 1000            # gymnasium's limit, and the task's horizon
collector:
  frames_per_batch: 6400     # 100 steps of each of the 64 envs
loss:
  entropy_coeff: 0.0         # as the field's MuJoCo PPO (CleanRL, Stable-Baselines3)
