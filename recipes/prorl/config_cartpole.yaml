# PRO-RL on CartPole: every setting can be overridden on the command line (key=value).
task: cartpole
seed: 0
device: cpu          # "cuda" moves the surrogate, the networks and the losses to the GPU
threads: 2           # torch intra-op threads (re-set after collection, see TORCHRL_NOTES)
resume: false        # continue the run in the output directory from its checkpoint
overwrite: false     # allow reusing an output directory that holds another run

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
  num_envs: 16               # surrogate envs stepped in parallel
  num_realizations: 256      # K, realizations of Φ per step
  hold_realizations: false   # true: K realizations fixed per episode (default: fresh each step, Eq. 6)
  max_steps: 200

reliability:
  estimator: empirical       # empirical | kde
  next_state: env            # mode (the paper) | mean | median | sample | env (the episode's own φ)
  bandwidth: scott           # scott | silverman
  shaping: 0.0               # weight of the task reward added to the reliability (0 = the paper)

network:
  hidden: [64, 64]
  activation: tanh
  shared: false

collector:
  frames_per_batch: 3200     # num_envs x 200: whole episodes each batch
  total_frames: 160000

loss:
  gamma: 0.99
  gae_lambda: 0.95
  clip_epsilon: 0.2
  ppo_epochs: 10
  mini_batch_size: 256
  entropy_coeff: 0.01
  critic_coeff: 0.5
  loss_critic_type: smooth_l1

optim:
  lr: 3.0e-4
  anneal_lr: true
  max_grad_norm: 0.5

evaluation:
  every: 10                  # iterations between evaluations on the exact env
  episodes: 100
  final_episodes: 1000
  gym_episodes: 100
  map_size: 21
  map_episodes_per_cell: 4

checkpoint:
  every: 5                   # iterations between checkpoints
  stop_after: 0              # >0: stop after this many iterations of this invocation (resume later)

logger:
  backend: csv               # csv | tensorboard | wandb | "" (none)
  exp_name: prorl_cartpole

hydra:
  run:
    dir: outputs/${task}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/${task}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
