# @package _global_
# EPOpt-PPO (Rajeswaran et al., 2017): domain randomization whose updates use the worst
# epopt.epsilon of each batch's episodes by return, in its own regime: every batch is
# env.num_envs whole trajectories (the paper samples 240 per iteration; with 100 of 200 steps,
# ε = 0.1 trains each update on the 10 worst), within the same real-simulator budget
# (collector.total_frames) as the other baselines.
method: epopt
env:
  num_envs: 100
  max_steps: 200             # episodes of the task's horizon, whose returns it ranks (CartPole's
                             # shared training limit is 400)
collector:
  frames_per_batch: 20000    # num_envs x env.max_steps: whole episodes, new ones each batch
  reset_each_batch: true
  stagger: false             # whole episodes each batch: nothing to spread
loss:
  clip_epsilon: 0.2          # its own: with Pendulum's shared 0.1 it collapsed (3 seeds, memoryless /
                             # window / UP-OSI: 0.659 / 0.281 / 0.334 against 0.829 / 0.828 / 0.776)
