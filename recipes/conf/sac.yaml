# SAC on the PRO-RL training env (recipes/sac.py): PRO-RL's data, surrogate and reliability
# reward, TorchRL's SACLoss in place of PPO. The settings and their defaults are
# prorl_recipes.config.SACConfig.
defaults:
  - sac_schema
  - task: pendulum
  - optional tasks/reliability@reliability: ${task}  # the task's reliability reward, shared with PRO-RL
  - optional tasks/sac@_global_: ${task}          # SAC's own settings on the task
  - optional tasks/evaluation@evaluation: ${task}  # the task's validation sizes, shared by every recipe
  - shared/run_dir                                # the run directory checked and locked before Hydra writes
  - _self_

logger:
  exp_name: sac_${task}

hydra:
  run:
    dir: outputs/sac_${task}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/sac_${task}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
