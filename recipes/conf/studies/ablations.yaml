# The ablations study of recipes/compare.py (--study ablations): each row a PRO-RL run with its
# overrides; a row without overrides is the task's default run (the methods study's PRO-RL row),
# shared by every group that holds it.
tasks: [cartpole, pendulum]
rows:
  - {group: threshold, row: "r_th = -0.1", task: pendulum, overrides: [reliability.threshold=-0.1]}
  - {group: threshold, row: "r_th = -0.01 (paper)", task: pendulum, overrides: []}
  - {group: threshold, row: "r_th = -0.001", task: pendulum, overrides: [reliability.threshold=-0.001]}
  - {group: K, row: "K = 16", task: cartpole, overrides: [env.num_realizations=16]}
  - {group: K, row: "K = 64 (default)", task: cartpole, overrides: []}
  - {group: K, row: "K = 256", task: cartpole, overrides: [env.num_realizations=256]}
  - {group: K, row: "K = 16 (default)", task: pendulum, overrides: []}
  - {group: K, row: "K = 64", task: pendulum, overrides: [env.num_realizations=64]}
  - {group: data, row: "LHS, N = 5000 (default)", task: cartpole, overrides: []}
  - {group: data, row: "random rollouts, N = 5000", task: cartpole, overrides: [data.n=5000, data.source=random]}
  - {group: reward, row: "reliability (default)", task: cartpole, overrides: []}
  - {group: reward, row: "task reward on the surrogate", task: cartpole, overrides: [reliability.weight=0.0, reliability.shaping=1.0]}
  - {group: next state, row: "env (default)", task: cartpole, overrides: []}
  - {group: next state, row: "mode (paper)", task: cartpole, overrides: [reliability.next_state=mode]}
  - {group: next state, row: "mean", task: cartpole, overrides: [reliability.next_state=mean]}
  - {group: next state, row: "sample", task: cartpole, overrides: [reliability.next_state=sample]}
  - {group: next state, row: "env (default)", task: pendulum, overrides: []}
  - {group: next state, row: "mode (paper)", task: pendulum, overrides: [reliability.next_state=mode]}
  - {group: estimator, row: "empirical (default)", task: cartpole, overrides: []}
  - {group: estimator, row: "kde", task: cartpole, overrides: [reliability.estimator=kde]}
  - {group: window, row: "mlp (no history)", task: pendulum, overrides: [policy=mlp]}
  - {group: window, row: "osi, H = 4", task: pendulum, overrides: [policy.window=4]}
  - {group: window, row: "osi, H = 8 (default)", task: pendulum, overrides: []}
  - {group: window, row: "osi, H = 16", task: pendulum, overrides: [policy.window=16]}
  - {group: window, row: "osi, H = 32", task: pendulum, overrides: [policy.window=32]}
  - {group: realizations, row: "all of Φ (Eq. 6)", task: pendulum, overrides: [env.realization_spread=null]}
  - {group: realizations, row: "around φ, s = 0.1 (default)", task: pendulum, overrides: []}
  - {group: realizations, row: "the episode's φ, s = 0", task: pendulum, overrides: [env.realization_spread=0.0]}
  - {group: reward, row: "reliability (default)", task: pendulum, overrides: []}
  - {group: reward, row: "reliability weight 0.5", task: pendulum, overrides: [reliability.weight=0.5]}
  - {group: reward, row: "task reward on the surrogate", task: pendulum, overrides: [reliability.weight=0.0, reliability.shaping=1.0]}
  - {group: data, row: "N = 2000 (default)", task: pendulum, overrides: []}
  - {group: data, row: "N = 5000", task: pendulum, overrides: [data.n=5000]}
  - {group: data, row: "N = 10000", task: pendulum, overrides: [data.n=10000]}
  - {group: data, row: "N = 20000", task: pendulum, overrides: [data.n=20000]}
  - {group: data, row: "N = 50000", task: pendulum, overrides: [data.n=50000]}
  - {group: simulator, row: "learned surrogate (default)", task: pendulum, overrides: []}
  - {group: simulator, row: "exact simulator (no surrogate)", task: pendulum, overrides: [env.simulator=exact]}
