# The methods study of recipes/compare.py (--study methods): PRO-RL against the PPO baselines,
# each row a recipe with its overrides, on every task of the study (the reference controllers
# the task supports are added as rows of their own).
tasks: [cartpole, pendulum]
rows:
  - {name: PRO-RL, recipe: prorl}
  - {name: PPO nominal, recipe: baseline, overrides: [method=nominal], real_frames: true}
  - {name: PPO DR, recipe: baseline, overrides: [method=dr], real_frames: true}
  - {name: EPOpt-PPO, recipe: baseline, overrides: [method=epopt], real_frames: true}
