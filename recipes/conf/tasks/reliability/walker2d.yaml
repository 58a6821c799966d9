# Walker2d's reliability reward (PRO-RL and SAC).
threshold: 2.0               # a healthy step (1) at the success speed of 1 m/s (the task's threshold)
shaping: 1.0                 # random actions meet 2.0 at 0.3% of their steps: alone it is too sparse to start from
