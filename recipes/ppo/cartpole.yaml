# The PPO settings every CartPole recipe shares (PRO-RL and the baselines compose this file),
# so that methods differ only in the env, the reward and the episode selection.
defaults:
  - /shared/evaluation@evaluation
  - /policy@policy: mlp        # mlp | history (policy=history on the command line)
  - _self_

task: cartpole
seed: 0
device: cpu          # "cuda" moves the networks and the losses (and any surrogate) to the GPU
threads: 2           # torch intra-op threads
compile: false       # true: the PPO losses through torch.compile (same math, float rounding; compiles
                     # at the first minibatch, needs a C++ compiler; pays where the update is long)
resume: false        # continue the run in the output directory from its checkpoint
overwrite: false     # allow reusing an output directory that holds another run

env:
  num_envs: 128              # envs stepped in parallel (PRO-RL: B x K = 8k surrogate rows a step)
  max_steps: 400             # training episodes' step limit, twice the task's 200 (which validation
                             # and success keep): a slow drift of the cart shows before the limit
                             # cuts it off (200 before; PRO-RL seeds 0-17 0.987 -> 1.000, README)

network:
  hidden: [64, 64]
  activation: tanh
  shared: false
  critic_params: false       # the critic also reads the episode's true φ (asymmetric actor-critic)

collector:
  frames_per_batch: 3200     # num_envs x 25 steps of each env per batch; episodes run on
  reset_each_batch: false    # true: every batch starts new episodes (EPOpt ranks whole ones)
  stagger: false             # true: the first episodes end at random steps, so that every batch
                             # holds every phase of an episode (training.staggered_reset)
  total_frames: 160000

loss:
  gamma: 0.99
  gae_lambda: 0.95
  clip_epsilon: 0.1          # 0.2 before: PRO-RL seeds 0-17 0.944 -> 0.987 static, collapsed
                             # seeds (< 0.9) 2 -> 1 (README)
  ppo_epochs: 5              # 10 before, with minibatches of 400: a quarter of the gradient steps;
                             # PRO-RL seeds 0-17 1.000 either way, a run 23-31 s against 32-37 (README);
                             # EPOpt keeps 10 of 400 (../method/cartpole/epopt.yaml)
  advantage_each_epoch: true # GAE again with the updated critic before each epoch (false: once a batch)
  mini_batch_size: 800       # 4 minibatches an epoch
  entropy_coeff: 0.03         # 0.01 before: 9 seeds, PRO-RL 0.934 -> 0.985, DR 0.687 -> 0.766 (README)
  critic_coeff: 0.5
  loss_critic_type: smooth_l1

optim:
  lr: 3.0e-4
  anneal_lr: true
  max_grad_norm: 0.5

checkpoint:
  every: 5                   # iterations between checkpoints
  stop_after: 0              # >0: stop after this many iterations of this invocation (resume later)

logger:
  backend: csv               # csv | tensorboard | wandb | "" (none)
