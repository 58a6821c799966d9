# @package _global_
# PRO-RL on Pendulum: every setting can be overridden on the command line (key=value).
# The PPO, network and evaluation settings come from ../ppo/pendulum.yaml, shared with the baselines;
# the data and surrogate settings and the reliability reward from ../shared/, shared with SAC.
defaults:
  - /prorl_schema          # the settings and their types (prorl_recipes.config)
  - /ppo/pendulum@_here_
  - /shared/data@data
  - /shared/surrogate@surrogate
  - /shared/reliability_pendulum@reliability
  - /shared/run_dir       # the run directory taken before Hydra writes into it
  - _self_

compile: true        # the PPO losses through torch.compile: an update 1.20 s instead of 1.74 s alone,
                     # seeds 0-2 0.968 either way (README); the shared default and the baselines: false

data:
  n: 2000            # real transitions (20,000 before: seeds 0-2 0.965 -> 0.968, seeds 0-5 0.962 -> 0.960,
                     # fit 18 s -> 2 s; the data ablation is flat from 2,000 to 50,000, README)

env:
  num_realizations: 16       # K, realizations of Φ per step (64 before: seeds 0-5 0.941 -> 0.942,
                             # collection 23 s -> 14-15 s, README)
  hold_realizations: false   # true: K realizations fixed per episode (default: fresh each step, Eq. 6)
  realization_spread: 0.1    # s: the K realizations around the episode's φ, s·σ (3 seeds at H = 8: 0.940
                             # against 0.929 from all of Φ, README ablations); null: from all of Φ (Eq. 6)
  simulator: surrogate       # surrogate | exact: the same PPO on the exact physics (what the surrogate costs)

logger:
  exp_name: prorl_pendulum

hydra:
  run:
    dir: outputs/${task}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/${task}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
