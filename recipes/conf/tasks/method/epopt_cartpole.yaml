# @package _global_
# EPOpt-PPO's own update on CartPole (method=epopt task=cartpole): its updates train on the worst tenth of each batch's
# episodes, so it keeps 10 epochs of minibatches of 400 (50 gradient steps a batch).
loss:
  ppo_epochs: 10
  mini_batch_size: 400
