# @package _global_
# EPOpt-PPO (Rajeswaran et al., 2017): domain randomization whose updates use the worst
# epopt.epsilon of each batch's episodes by return, in its own regime: every batch is
# env.num_envs whole trajectories of the task's horizon, within the same real-simulator budget
# (collector.total_frames) as the other baselines.
method: epopt
env:
  num_envs: 100
  max_steps: 200
collector:
  frames_per_batch: 20000    # num_envs x env.max_steps: whole episodes, new ones each batch
  reset_each_batch: true
  stagger: false             # whole episodes each batch: nothing to spread
loss:
  clip_epsilon: 0.2
