# The PPO settings every Pendulum recipe shares (PRO-RL and the baselines compose this file),
# so that methods differ only in the env, the reward and the episode selection.
defaults:
  - /shared/evaluation@evaluation
  - /policy@policy: osi        # mlp | history | recurrent | osi (the default: UP-OSI)
  - _self_

task: pendulum
seed: 0
device: cpu          # "cuda" moves the networks and the losses (and any surrogate) to the GPU
threads: 2           # torch intra-op threads
compile: false       # true: the PPO losses through torch.compile (same math, float rounding; compiles
                     # at the first minibatch, needs a C++ compiler; pays where the update is long)
resume: false        # continue the run in the output directory from its checkpoint
overwrite: false     # allow reusing an output directory that holds another run

env:
  num_envs: 512              # envs stepped in parallel (PRO-RL: B x K = 8k surrogate rows a step)
  max_steps: 200

network:
  hidden: [64, 64]
  activation: tanh
  shared: false
  critic_params: true        # the critic also reads the episode's true φ (asymmetric actor-critic;
                             # every env carries it, DR's too): PRO-RL UP-OSI seeds 0-2 0.955 -> 0.965 (README)

collector:
  frames_per_batch: 12800    # num_envs x 25 steps of each env per batch; episodes run on
  reset_each_batch: false    # true: every batch starts new episodes (EPOpt ranks whole ones)
  stagger: true              # the first episodes end at random steps, so that every batch holds
                             # every phase of an episode (training.staggered_reset; Pendulum never
                             # terminates: with false all 512 episodes run in step; seeds 0-5:
                             # 0.935 -> 0.941, README)
  total_frames: 960000

loss:
  gamma: 0.98
  gae_lambda: 0.95
  clip_epsilon: 0.1          # 0.2 before: PRO-RL UP-OSI seeds 0-5 0.942 -> 0.947, p5 -441 -> -418 (README)
  ppo_epochs: 20             # passes over each batch (10 before: 3 seeds 0.902 -> 0.915)
  advantage_each_epoch: true # GAE again with the updated critic before each epoch (false: once a batch)
  mini_batch_size: 1600      # 8 minibatches an epoch
  entropy_coeff: 0.02        # TanhNormal's sampled entropy (0 before: 3 seeds 0.870 -> 0.902)
  critic_coeff: 0.5
  loss_critic_type: smooth_l1

optim:
  lr: 1.0e-3
  anneal_lr: true
  max_grad_norm: 0.5

checkpoint:
  every: 5                   # iterations between checkpoints
  stop_after: 0              # >0: stop after this many iterations of this invocation (resume later)

logger:
  backend: csv               # csv | tensorboard | wandb | "" (none)
