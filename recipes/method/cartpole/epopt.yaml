# @package _global_
# EPOpt-PPO's own PPO update on CartPole (../../baselines/config_cartpole.yaml composes it after
# ../epopt.yaml). Its updates train on the worst tenth of each batch's episodes, 2,000 frames: the
# shared 5 epochs of minibatches of 800 (../../ppo/cartpole.yaml) would leave it 15 gradient steps
# a batch, 120 in the run (seeds 0-8: 0.283 static against 0.701, README), so it keeps the 10
# epochs of 400 it had (50 a batch).
loss:
  ppo_epochs: 10
  mini_batch_size: 400
