# HalfCheetah-v5's validation, shared by every recipe: 1,000-step episodes, sized to minutes of the
# exact simulator (about 1.5 M steps; a Hopper run's took 8.5 min on this shared 2-core CPU with
# 200 episodes a check and 50 a drift point, 2.9 of them for the maps and the grid). RRLS's grid
# of 10 values a parameter (1,000 points) at ONE episode a point: the field's 30 would be 30 M
# steps, and with Φ's noise at zero an episode of a point varies only with p0's reset.
every: 25
episodes: 20
final_episodes: 100
gym_episodes: 20
map_size: 5
map_episodes_per_cell: 1
curve_episodes: 20
grid_points: 1000
grid_episodes: 1
