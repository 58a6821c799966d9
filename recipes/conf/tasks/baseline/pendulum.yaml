# @package _global_
# The baselines' own settings on Pendulum.
epopt:
  warmup: 12                 # a quarter of EPOpt's iterations
