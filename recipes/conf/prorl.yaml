# PRO-RL (recipes/prorl.py): LHS data -> surrogate -> PPO on the reliability reward -> validation.
# The settings and their defaults are prorl_recipes.config.ProRLConfig; the files under tasks/
# hold what a task changes. Every setting can be overridden on the command line (key=value).
defaults:
  - prorl_schema
  - task: cartpole                                 # a task of torchrl_prorl/tasks/registry.py
  - optional tasks/ppo@_global_: ${task}           # the task's PPO settings, shared with the baselines
  - optional tasks/reliability@reliability: ${task}  # the task's reliability reward, shared with SAC
  - optional tasks/prorl@_global_: ${task}         # PRO-RL's own settings on the task
  - policy: null                                   # policy/: mlp | history | recurrent | osi (null: the task's)
  - optional tasks/evaluation@evaluation: ${task}  # the task's validation sizes, shared by every recipe
  - shared/run_dir                                # the run directory checked and locked before Hydra writes
  - _self_

logger:
  exp_name: prorl_${task}

hydra:
  run:
    dir: outputs/${task}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/${task}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
