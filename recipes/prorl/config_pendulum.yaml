# @package _global_
# PRO-RL on Pendulum: every setting can be overridden on the command line (key=value).
# The PPO, network and evaluation settings come from ../ppo/pendulum.yaml, shared with the baselines.
defaults:
  - /ppo/pendulum@_here_
  - _self_

data:
  n: 20000           # real-simulator transitions of the Latin hypercube
  source: lhs        # lhs | random (random-policy rollouts, the paper's contrast)

surrogate:                   # the paper's training: epochs 50, batch_size 32, lr 1e-3,
  hidden: [32, 32]           # weight_decay 1e-4, schedule constant (held-out error misses 0.05)
  activation: elu
  epochs: 600
  batch_size: 512
  lr: 3.0e-3
  weight_decay: 0.0
  schedule: cosine           # constant | cosine
  holdout: 0.1

env:
  num_realizations: 64       # K, realizations of Φ per step
  hold_realizations: false   # true: K realizations fixed per episode (default: fresh each step, Eq. 6)
  realization_spread: null   # null: the K realizations from all of Φ (Eq. 6); s: around the episode's φ, s·σ

reliability:
  threshold: -0.01           # r_threshold: the step is reliable where r_t >= this (the paper's)
  estimator: empirical       # empirical | kde
  next_state: env            # mode (the paper) | mean | median | sample | env (the episode's own φ)
  bandwidth: scott           # scott | silverman
  shaping: 1.0               # weight of the normalised task reward added to the reliability
                             # (0 = the paper: reliability >= -0.01 is too sparse to swing up)
  weight: 1.0                # of the reliability in the reward (0 with shaping 1: the plain task reward)

logger:
  exp_name: prorl_pendulum

hydra:
  run:
    dir: outputs/${task}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/${task}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
