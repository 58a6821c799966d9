# InvertedPendulum's reliability reward (PRO-RL and SAC).
threshold: 1.0               # gymnasium's reward is 1 while the pole survives: the step is reliable where it does
