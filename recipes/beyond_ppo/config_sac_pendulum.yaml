# @package _global_
# SAC on the PRO-RL training env (Pendulum): every setting can be overridden (key=value).
# The data, surrogate, reliability and evaluation settings are PRO-RL's (../shared/); env,
# network and logger mean what they mean in ../prorl/config_pendulum.yaml; collector, buffer,
# loss, optim and target_update are SAC's own.
defaults:
  - /sac_schema            # the settings and their types (prorl_recipes.config)
  - /shared/data@data
  - /shared/surrogate@surrogate
  - /shared/reliability_pendulum@reliability
  - /shared/evaluation@evaluation
  - /shared/run_dir       # the run directory taken before Hydra writes into it
  - _self_

task: pendulum
seed: 0
device: cpu          # "cuda" moves the surrogate, the networks and the loss to the GPU
threads: 1           # torch intra-op threads (re-set after collection, see TORCHRL_NOTES)
resume: false        # not supported by this recipe: true raises
overwrite: false     # allow reusing an output directory that holds another run

env:
  num_envs: 8                # surrogate envs stepped in parallel
  num_realizations: 64       # K, realizations of Φ per step
  hold_realizations: false   # true: K realizations held per episode (false: fresh each step, Eq. 6)
  realization_spread: null   # null: the K realizations from all of Φ (Eq. 6); s: around the episode's φ, s·σ
  max_steps: 200

network:                     # the actor's (the PRO-RL TanhNormal actor) and each Q network's
  hidden: [128, 128]
  activation: relu
  shared: false              # SAC's actor and Q networks read different inputs: must be false

collector:
  frames_per_batch: 400      # num_envs x 50 steps
  total_frames: 32000
  init_random_frames: 2000   # uniform random actions before the first update

buffer:
  size: 100000               # transitions kept (LazyTensorStorage)

loss:
  gamma: 0.99
  num_qvalue_nets: 2
  loss_function: l2          # l2 | smooth_l1 | l1
  alpha_init: 0.1            # the entropy temperature at the start
  fixed_alpha: false         # true: keep alpha_init; false: tune it to target_entropy
  target_entropy: -1.0       # -(action dim)

optim:
  lr: 1.0e-3
  batch_size: 256
  updates_per_batch: 400     # gradient steps per collected batch (UTD = this / frames_per_batch)

target_update:
  tau: 0.005                 # SoftUpdate: target <- (1 - tau) target + tau online

logger:
  backend: csv               # csv | tensorboard | wandb | "" (none)
  exp_name: sac_pendulum

hydra:
  run:
    dir: outputs/sac_pendulum/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/sac_pendulum/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
