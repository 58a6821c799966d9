# @package _global_
# PRO-RL's own settings on CartPole.
data:
  n: 5000
surrogate:
  epochs: 300
collector:
  total_frames: 64000        # steps on the surrogate (the baselines keep their 160,000 real ones)
env:
  num_realizations: 64
