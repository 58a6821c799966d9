# @package _global_
# PRO-RL's own settings on Acrobot, whose RK4 step over 0.2 s is harder to learn.
data:
  n: 50000
surrogate:
  hidden: [64, 64]
