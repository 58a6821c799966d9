# HalfCheetah's reliability reward (PRO-RL and SAC).
threshold: 2.0               # a step at the success speed of 2 m/s (the task's threshold)
shaping: 1.0                 # random actions meet 2.0 at 1% of their steps: alone it is too sparse to start from
