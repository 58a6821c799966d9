# The PPO baselines (recipes/baseline.py): PRO-RL's PPO on the exact probabilistic env with the
# task reward; collector.total_frames is their budget of real-simulator transitions. The settings
# and their defaults are prorl_recipes.config.BaselineConfig.
defaults:
  - baseline_schema
  - task: cartpole
  - optional tasks/ppo@_global_: ${task}     # the task's PPO settings, shared with PRO-RL
  - optional tasks/baseline@_global_: ${task}  # the baselines' own settings on the task
  - policy: null                          # policy/: mlp | history | recurrent | osi (null: the task's)
  - method: dr                            # method/: nominal | dr | epopt
  - optional tasks/method@_global_: ${method}_${task}  # a method's own settings on the task
  - optional tasks/evaluation@evaluation: ${task}  # the task's validation sizes, shared by every recipe
  - shared/run_dir                                # the run directory checked and locked before Hydra writes
  - _self_

logger:
  exp_name: ${method}_${task}

hydra:
  run:
    dir: outputs/baselines/${method}_${task}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/baselines/${method}_${task}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
