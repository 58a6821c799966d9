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
   * - window: mlp (no history)
     - 1
     - 20,000
     - 404
     - 0.797
     - −211.8
     - −695.8
     - 0.383
     - 0.734
     - 0.773
     - 0.775
   * - window: H = 4
     - 1
     - 20,000
     - 114
     - 0.726
     - −295.1
     - −936.5
     - 0.404
     - 0.695
     - 0.705
     - 0.702
   * - window: H = 8
     - 1
     - 20,000
     - 119
     - 0.810
     - −254.1
     - −804.0
     - 0.442
     - 0.757
     - 0.780
     - 0.788
   * - window: H = 16
     - 1
     - 20,000
     - 112
     - 0.754
     - −271.0
     - −750.4
     - 0.422
     - 0.728
     - 0.728
     - 0.731
   * - realizations: all of Φ (Eq. 6, default)
     - 1
     - 20,000
     - 404
     - 0.797
     - −211.8
     - −695.8
     - 0.383
     - 0.734
     - 0.773
     - 0.775
   * - realizations: around φ, s = 0.1
     - 1
     - 20,000
     - 90
     - 0.769
     - −230.8
     - −751.8
     - 0.388
     - 0.707
     - 0.757
     - 0.746
   * - realizations: the episode's φ, s = 0
     - 1
     - 20,000
     - 96
     - 0.781
     - −232.1
     - −739.4
     - 0.388
     - 0.729
     - 0.761
     - 0.758
   * - data: N = 2000
     - 1
     - 2,000
     - 81
     - 0.718
     - −242.1
     - −800.1
     - 0.358
     - 0.625
     - 0.634
     - 0.694
   * - data: N = 5000
     - 1
     - 5,000
     - 86
     - 0.774
     - −231.0
     - −733.5
     - 0.401
     - 0.716
     - 0.747
     - 0.751
   * - data: N = 10000
     - 1
     - 10,000
     - 87
     - 0.784
     - −223.3
     - −716.1
     - 0.406
     - 0.719
     - 0.739
     - 0.761
   * - data: N = 20000 (default)
     - 1
     - 20,000
     - 404
     - 0.797
     - −211.8
     - −695.8
     - 0.383
     - 0.734
     - 0.773
     - 0.775
   * - data: N = 50000
     - 1
     - 50,000
     - 151
     - 0.818
     - −216.6
     - −718.7
     - 0.413
     - 0.761
     - 0.798
     - 0.797

Mean ± standard deviation over seeds; success and returns over 1,000 realizations of Φ on the exact simulator. Real-simulator transitions count training only (validation spends the same ~640,000 for every method).
