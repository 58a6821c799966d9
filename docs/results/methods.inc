.. list-table:: cartpole
   :header-rows: 1

   * - method
     - seeds
     - real-sim transitions (training)
     - wall time, s
     - success, 1,000 static
     - return mean
     - return p5
     - map cells passing
     - success, drift
     - success, abrupt
     - certificate lower bound
   * - PRO-RL
     - 3
     - 20,000 ± 0
     - 391 ± 147
     - 1.000 ± 0.000
     - 200.0 ± 0.0
     - 200.0 ± 0.0
     - 1.000 ± 0.000
     - 0.998 ± 0.002
     - 1.000 ± 0.000
     - 0.997 ± 0.000
   * - PPO nominal
     - 3
     - 160,000 ± 0
     - 134 ± 18
     - 1.000 ± 0.000
     - 200.0 ± 0.0
     - 200.0 ± 0.0
     - 1.000 ± 0.000
     - 0.997 ± 0.003
     - 1.000 ± 0.000
     - 0.997 ± 0.000
   * - PPO DR
     - 3
     - 160,000 ± 0
     - 84 ± 10
     - 1.000 ± 0.000
     - 200.0 ± 0.0
     - 200.0 ± 0.0
     - 1.000 ± 0.000
     - 0.996 ± 0.002
     - 1.000 ± 0.000
     - 0.997 ± 0.000
   * - EPOpt-PPO
     - 3
     - 160,000 ± 0
     - 87 ± 7
     - 0.005 ± 0.005
     - 141.5 ± 13.8
     - 131.7 ± 11.2
     - 0.013 ± 0.012
     - 0.001 ± 0.002
     - 0.002 ± 0.003
     - 0.002 ± 0.003
   * - LQR (nominal)
     - 1
     - 0
     - 29
     - 1.000
     - 200.0
     - 200.0
     - 0.977
     - 0.996
     - 1.000
     - 0.997
   * - LQR (oracle)
     - 1
     - 0
     - 10
     - 1.000
     - 200.0
     - 200.0
     - 1.000
     - 0.999
     - 1.000
     - 0.997

.. list-table:: pendulum
   :header-rows: 1

   * - method
     - seeds
     - real-sim transitions (training)
     - wall time, s
     - success, 1,000 static
     - return mean
     - return p5
     - map cells passing
     - success, drift
     - success, abrupt
     - certificate lower bound
   * - PRO-RL
     - 3
     - 20,000 ± 0
     - 431 ± 25
     - 0.811 ± 0.022
     - −219.3 ± 23.5
     - −707.6 ± 76.3
     - 0.407 ± 0.024
     - 0.742 ± 0.025
     - 0.781 ± 0.027
     - 0.789 ± 0.023
   * - PPO nominal
     - 3
     - 960,000 ± 0
     - 340 ± 36
     - 0.595 ± 0.199
     - −242.6 ± 11.4
     - −849.3 ± 25.1
     - 0.329 ± 0.059
     - 0.520 ± 0.178
     - 0.480 ± 0.231
     - 0.571 ± 0.199
   * - PPO DR
     - 3
     - 960,000 ± 0
     - 339 ± 56
     - 0.840 ± 0.025
     - −182.8 ± 11.4
     - −626.9 ± 19.4
     - 0.423 ± 0.020
     - 0.759 ± 0.036
     - 0.781 ± 0.052
     - 0.819 ± 0.026
   * - EPOpt-PPO
     - 3
     - 960,000 ± 0
     - 148 ± 2
     - 0.839 ± 0.018
     - −197.0 ± 17.4
     - −620.9 ± 87.0
     - 0.410 ± 0.004
     - 0.767 ± 0.029
     - 0.794 ± 0.041
     - 0.818 ± 0.019
   * - swing-up + LQR (nominal)
     - 1
     - 0
     - 14
     - 0.835
     - −204.5
     - −914.5
     - 0.456
     - 0.760
     - 0.800
     - 0.814
   * - swing-up + LQR (oracle)
     - 1
     - 0
     - 3
     - 0.992
     - −115.1
     - −268.3
     - 0.789
     - 0.960
     - 0.975
     - 0.986

Mean ± standard deviation over seeds; success and returns over 1,000 realizations of Φ on the exact simulator. Real-simulator transitions count training only (validation spends the same ~640,000 for every method).
