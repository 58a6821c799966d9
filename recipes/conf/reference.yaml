# Classical reference controllers (recipes/reference.py), validated like the learned ones (no
# learning). The settings and their defaults are prorl_recipes.config.ReferenceConfig.
defaults:
  - reference_schema
  - task: cartpole
  - optional tasks/reference@_global_: ${task}  # the task's controller
  - optional tasks/evaluation@evaluation: ${task}  # the task's validation sizes, shared by every recipe
  - shared/run_dir                                # the run directory checked and locked before Hydra writes
  - _self_

hydra:
  run:
    dir: outputs/baselines/reference_${controller}${oracle}_${task}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/baselines/reference_${controller}${oracle}_${task}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
