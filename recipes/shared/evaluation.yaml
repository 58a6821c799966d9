# How every recipe validates its controller on the exact simulator and on gymnasium.
every: 10                  # iterations between evaluations on the exact env
episodes: 100
final_episodes: 1000
gym_episodes: 100
map_size: 21
map_episodes_per_cell: 4
