# Pendulum's reliability reward (PRO-RL and SAC).
threshold: -0.01             # the paper's
shaping: 1.0                 # reliability >= -0.01 alone is too sparse to swing up
