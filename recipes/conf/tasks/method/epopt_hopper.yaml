# @package _global_
# EPOpt's regime on a task of 1,000-step episodes: every batch whole trajectories of the horizon
# (method/epopt.yaml's are 200 steps long).
env:
  num_envs: 20
  max_steps: 1000
collector:
  frames_per_batch: 20000    # num_envs x env.max_steps
