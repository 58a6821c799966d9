# @package _global_
# PRO-RL on CartPole: every setting can be overridden on the command line (key=value).
# The PPO, network and evaluation settings come from ../ppo/cartpole.yaml, shared with the baselines;
# the data and surrogate settings from ../shared/, shared with SAC.
defaults:
  - /prorl_schema          # the settings and their types (prorl_recipes.config)
  - /ppo/cartpole@_here_
  - /shared/data@data
  - /shared/surrogate@surrogate
  - /shared/run_dir       # the run directory taken before Hydra writes into it
  - _self_

data:
  n: 5000            # real transitions (20,000 before; with K = 64, seeds 0-8: 0.985 -> 1.000, README)

surrogate:
  epochs: 300                # of ../shared/surrogate.yaml's 600: seeds 0-17 1.000 either way, the fit in
                             # 3.4 s instead of 8.1 (held-out error of theta_dot 0.061 against 0.043, README)

collector:
  total_frames: 64000        # PRO-RL's own: steps on the surrogate (the baselines keep the 160,000 of
                             # ../ppo/cartpole.yaml, their budget of real-simulator steps); with the
                             # 400-step training episodes, seeds 0-17: 1.000 (160,000: 1.000; 32,000:
                             # 0.990; README)

env:
  num_realizations: 64       # K, realizations of Φ per step (256 before; collection about 3x cheaper)
  hold_realizations: false   # true: K realizations fixed per episode (default: fresh each step, Eq. 6)
  realization_spread: null   # null: the K realizations from all of Φ (Eq. 6); s: around the episode's φ, s·σ
  simulator: surrogate       # surrogate | exact: the same PPO on the exact physics (what the surrogate costs)

reliability:
  threshold: 1.0             # r_threshold: the step is reliable where r_t >= this (the paper's)
  estimator: empirical       # empirical | kde
  next_state: env            # mode (the paper) | mean | median | sample | env (the episode's own φ)
  bandwidth: scott           # scott | silverman
  shaping: 0.0               # weight of the task reward added to the reliability (0 = the paper)
  weight: 1.0                # of the reliability in the reward (0 with shaping 1: the plain task reward)

logger:
  exp_name: prorl_cartpole

hydra:
  run:
    dir: outputs/${task}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/${task}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
