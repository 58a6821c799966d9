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
   * - threshold: r_th = -0.1
     - 1
     - 20,000
     - 331
     - 0.843
     - −193.0
     - −666.5
     - 0.422
     - 0.767
     - 0.800
     - 0.823
   * - threshold: r_th = -0.01 (paper)
     - 1
     - 20,000
     - 444
     - 0.789
     - −231.9
     - −709.7
     - 0.406
     - 0.729
     - 0.765
     - 0.767
   * - threshold: r_th = -0.001
     - 1
     - 20,000
     - 318
     - 0.708
     - −287.0
     - −892.3
     - 0.390
     - 0.647
     - 0.701
     - 0.683
   * - K: K = 16
     - 1
     - 20,000
     - 382
     - 0.771
     - −234.5
     - −766.2
     - 0.385
     - 0.704
     - 0.738
     - 0.748
   * - K: K = 64 (default)
     - 1
     - 20,000
     - 444
     - 0.789
     - −231.9
     - −709.7
     - 0.406
     - 0.729
     - 0.765
     - 0.767
   * - next state: env (default)
     - 1
     - 20,000
     - 444
     - 0.789
     - −231.9
     - −709.7
     - 0.406
     - 0.729
     - 0.765
     - 0.767
   * - next state: mode (paper)
     - 1
     - 20,000
     - 429
     - 0.577
     - −404.0
     - −1,273.2
     - 0.327
     - 0.500
     - 0.466
     - 0.551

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
   * - K: K = 16
     - 1
     - 20,000
     - 89
     - 1.000
     - 200.0
     - 200.0
     - 1.000
     - 1.000
     - 0.995
     - 0.997
   * - K: K = 64
     - 1
     - 20,000
     - 99
     - 0.992
     - 199.9
     - 200.0
     - 0.999
     - 0.971
     - 0.981
     - 0.986
   * - K: K = 256 (default)
     - 1
     - 20,000
     - 478
     - 1.000
     - 200.0
     - 200.0
     - 1.000
     - 1.000
     - 1.000
     - 0.997
   * - data: LHS, N = 5000
     - 1
     - 5,000
     - 86
     - 1.000
     - 200.0
     - 200.0
     - 1.000
     - 1.000
     - 1.000
     - 0.997
   * - data: random rollouts, N = 5000
     - 1
     - 5,000
     - 83
     - 1.000
     - 200.0
     - 200.0
     - 1.000
     - 1.000
     - 1.000
     - 0.997
   * - reward: reliability (default)
     - 1
     - 20,000
     - 478
     - 1.000
     - 200.0
     - 200.0
     - 1.000
     - 1.000
     - 1.000
     - 0.997
   * - reward: task reward on the surrogate
     - 1
     - 20,000
     - 95
     - 0.999
     - 200.0
     - 200.0
     - 1.000
     - 0.987
     - 0.993
     - 0.995
   * - next state: env (default)
     - 1
     - 20,000
     - 478
     - 1.000
     - 200.0
     - 200.0
     - 1.000
     - 1.000
     - 1.000
     - 0.997
   * - next state: mode (paper)
     - 1
     - 20,000
     - 117
     - 1.000
     - 200.0
     - 200.0
     - 1.000
     - 0.995
     - 1.000
     - 0.997
   * - next state: mean
     - 1
     - 20,000
     - 105
     - 1.000
     - 200.0
     - 200.0
     - 1.000
     - 0.998
     - 1.000
     - 0.997
   * - next state: sample
     - 1
     - 20,000
     - 105
     - 0.632
     - 194.9
     - 182.0
     - 0.616
     - 0.619
     - 0.634
     - 0.606
   * - estimator: empirical (default)
     - 1
     - 20,000
     - 478
     - 1.000
     - 200.0
     - 200.0
     - 1.000
     - 1.000
     - 1.000
     - 0.997
   * - estimator: kde
     - 1
     - 20,000
     - 100
     - 1.000
     - 200.0
     - 200.0
     - 1.000
     - 0.999
     - 1.000
     - 0.997

Mean ± standard deviation over seeds; success and returns over 1,000 realizations of Φ on the exact simulator. Real-simulator transitions count training only (validation spends the same ~640,000 for every method).
