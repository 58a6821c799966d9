# @package _global_
# Walker2d-v5's PPO settings, shared by PRO-RL and the baselines (RRLS's 3-D set: world friction 0.1-4, torso 0.1-5 kg, thigh 0.1-6 kg).
env:
  num_envs: 64
  max_steps: 1000            # gymnasium's limit, and the task's horizon
collector:
  frames_per_batch: 6400     # 100 steps of each of the 64 envs
loss:
  entropy_coeff: 0.0         # as the field's MuJoCo PPO (CleanRL, Stable-Baselines3)
# Validation of 1,000-step episodes, sized to a few minutes of the exact simulator (about 1.7 M
# steps): RRLS's grid of 10 values a parameter (1,000 points) at ONE episode a point (the field's
# 30 would be 30 M steps; with Φ's noise at zero an episode varies only with p0's 0.005-wide
# reset), 200 episodes a check and small maps.
evaluation:
  every: 25
  episodes: 20
  final_episodes: 200
  gym_episodes: 20
  map_size: 5
  map_episodes_per_cell: 1
  curve_episodes: 50
  grid_points: 1000
  grid_episodes: 1
