# CartPole's reliability reward (PRO-RL and SAC).
threshold: 1.0               # the paper's: the step is reliable where the pole stays up
