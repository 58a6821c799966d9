# @package _global_
# PRO-RL's own settings on a locomotion task (RRLS's 3-D set). A first default, not a tuned one:
# which data a one-step surrogate of contacts learns from is an open question (issue 44).
data:
  n: 50000                   # issue 42's ceiling of real transitions
surrogate:
  hidden: [256, 256]         # the two-layer width that fitted Hopper's one-step change (MUJOCO_NOTES.md)
  epochs: 200                # about 17,600 gradient steps of 512 rows (45,000 to train)
