# @package _global_
# Pendulum's reference controller: the energy-pumping swing-up, then LQR.
controller: swing_up
