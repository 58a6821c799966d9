# @package _global_
# PPO on the nominal model: φ fixed at Φ's mean, no noise; what most users train on.
method: nominal
