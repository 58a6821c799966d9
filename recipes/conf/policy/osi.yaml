# UP-OSI (Yu et al. 2017): an estimator reads the observation and the last `window` steps and
# estimates φ (trained by regression on the episode's true φ, known on the surrogate); the actor
# acts on the observation and that estimate (torchrl_prorl.policy, policy="osi").
kind: osi
