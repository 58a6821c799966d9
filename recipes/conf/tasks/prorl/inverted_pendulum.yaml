# @package _global_
# PRO-RL's own settings on InvertedPendulum-v5 (RRLS's set: pole 1-31 kg, cart 1-11 kg).
data:
  n: 50000                   # issue 42's ceiling; 20,000 left the 1 kg cart row of the grid failing
surrogate:
  hidden: [64, 64]
collector:
  total_frames: 640000       # steps on the surrogate (the baselines keep their 960,000 real ones)
