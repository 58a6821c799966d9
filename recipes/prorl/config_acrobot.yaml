# @package _global_
# PRO-RL on Acrobot: every setting can be overridden on the command line (key=value).
# The PPO, network and evaluation settings come from ../ppo/acrobot.yaml, shared with the baselines;
# the data and surrogate settings from ../shared/, shared with SAC.
defaults:
  - /prorl_schema          # the settings and their types (prorl_recipes.config)
  - /ppo/acrobot@_here_
  - /shared/data@data
  - /shared/surrogate@surrogate
  - /shared/run_dir       # the run directory taken before Hydra writes into it
  - _self_

data:
  n: 50000           # Acrobot's RK4 step over 0.2 s is harder to learn than the others' Euler steps

surrogate:
  hidden: [64, 64]   # with 20,000 points and [32, 32] the held-out error is 0.5-0.7 and PPO learns nothing

env:
  num_realizations: 16       # K, realizations of Φ per step
  hold_realizations: false   # true: K realizations fixed per episode (default: fresh each step, Eq. 6)
  realization_spread: null   # null: the K realizations from all of Φ (Eq. 6); s: around the episode's φ, s·σ
  simulator: surrogate       # surrogate | exact: the same PPO on the exact physics (what the surrogate costs)

reliability:
  threshold: 0.0             # r_threshold: the step is reliable where it reaches the goal (reward 0)
  estimator: empirical       # empirical | kde
  next_state: env            # mode (the paper) | mean | median | sample | env (the episode's own φ)
  bandwidth: scott           # scott | silverman
  shaping: 0.0               # weight of the task reward added to the reliability (0 = the paper)
  weight: 1.0                # of the reliability in the reward (0 with shaping 1: the plain task reward)

logger:
  exp_name: prorl_acrobot

hydra:
  run:
    dir: outputs/${task}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/${task}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
