# The real-simulator data of every recipe that learns a surrogate (PRO-RL, SAC).
n: 20000           # real-simulator transitions of the Latin hypercube
source: lhs        # lhs | random (random-policy rollouts, the paper's contrast)
