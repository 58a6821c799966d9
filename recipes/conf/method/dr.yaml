# @package _global_
# Domain randomization: φ ~ Φ at every episode, observation and control noise on.
method: dr
