# @package _global_
# The PPO baselines on CartPole: every setting can be overridden on the command line (key=value).
# They train on the exact probabilistic env with the task reward and share every PPO, network
# and evaluation setting with PRO-RL (../ppo/cartpole.yaml); collector.total_frames is their budget
# of real-simulator transitions.
defaults:
  - /baseline_schema       # the settings and their types (prorl_recipes.config)
  - /ppo/cartpole@_here_
  - /shared/run_dir       # the run directory taken before Hydra writes into it
  - _self_
  - /method: dr              # nominal | dr | epopt (../method/*.yaml: each method's settings)
  - optional /method/cartpole@_global_: ${method}  # a method's own settings on CartPole (EPOpt's update)

epopt:
  epsilon: 0.1               # the fraction of each batch's episodes, by return, an update uses
  warmup: 2                  # iterations that use every episode first (a quarter of them)

logger:
  exp_name: ${method}_cartpole

hydra:
  run:
    dir: outputs/baselines/${method}_${task}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/baselines/${method}_${task}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
