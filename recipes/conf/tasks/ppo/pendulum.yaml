# @package _global_
# Pendulum's PPO settings, shared by PRO-RL and the baselines.
policy:
  kind: osi                  # UP-OSI
env:
  num_envs: 512
network:
  critic_params: true
collector:
  frames_per_batch: 12800
  stagger: true              # Pendulum never terminates: without it all episodes run in step
loss:
  gamma: 0.98
  clip_epsilon: 0.1
  ppo_epochs: 20
  mini_batch_size: 1600
  entropy_coeff: 0.02
optim:
  lr: 1.0e-3
