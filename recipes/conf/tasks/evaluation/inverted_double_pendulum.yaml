# InvertedDoublePendulum-v5's validation, shared by every recipe: the two reward maps at 11 × 11
# cells of 2 episodes (the default 21 × 21 × 4 took about 4 of a run's 15 minutes alone, as long
# as its training); the grid stays the field's protocol at 3 values a parameter (81 points, 30
# episodes a point).
map_size: 11
map_episodes_per_cell: 2
