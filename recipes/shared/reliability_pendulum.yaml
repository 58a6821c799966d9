# The reliability reward on Pendulum (PRO-RL and SAC).
threshold: -0.01           # r_threshold: the step is reliable where r_t >= this (the paper's)
estimator: empirical       # empirical | kde
next_state: env            # mode (the paper) | mean | median | sample | env (the episode's own φ)
bandwidth: scott           # scott | silverman
shaping: 1.0               # weight of the normalised task reward added to the reliability
                           # (0 = the paper: reliability >= -0.01 is too sparse to swing up)
weight: 1.0                # of the reliability in the reward (0 with shaping 1: the plain task reward)
