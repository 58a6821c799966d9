# @package _global_
# Classical reference controllers, validated like the learned ones (no learning):
# `python recipes/baselines/reference.py task=pendulum controller=swing_up oracle=true`.
defaults:
  - /reference_schema      # the settings and their types (prorl_recipes.config)
  - /shared/evaluation@evaluation
  - /shared/run_dir       # the run directory taken before Hydra writes into it
  - _self_

task: cartpole
controller: lqr      # lqr (CartPole, Pendulum near upright) | swing_up (Pendulum)
oracle: false        # true: the controller reads every episode's true φ (not on gymnasium)
seed: 0
threads: 2
overwrite: false     # allow reusing an output directory that holds another run

hydra:
  run:
    dir: outputs/baselines/reference_${controller}${oracle}_${task}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/baselines/reference_${controller}${oracle}_${task}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
