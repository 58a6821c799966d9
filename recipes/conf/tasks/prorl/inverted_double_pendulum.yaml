# @package _global_
# PRO-RL's own settings on InvertedDoublePendulum-v5 (docs/results.rst, "MuJoCo:
# InvertedDoublePendulum", has the configurations tried, 3 seeds each or stopped early).
data:
  n: 50000                   # issue 42's ceiling; 20,000 with a 32 x 32 surrogate held on 1 seed of 3
  phi: uniform               # φ spread over Φ's support: every seed of 3 learns (one of the ensemble's alone did not)
env:
  phi: uniform               # and PPO trains on it too: a higher grid and static success on each seed of 3
surrogate:
  hidden: [64, 64]
  members: 5                 # an ensemble: 2 seeds of 3 held 0.96-1.00 late in training, against 1 of 3 with one network
