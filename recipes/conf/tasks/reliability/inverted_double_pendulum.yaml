# InvertedDoublePendulum's reliability reward (PRO-RL and SAC).
threshold: 0.0               # a surviving state earns >= 8.99 less its velocity penalty, a terminated one <= -1
