# The surrogate's training, shared by every recipe that learns one (PRO-RL, SAC). The paper's:
# epochs 50, batch_size 32, lr 1e-3, weight_decay 1e-4, schedule constant (its held-out error
# misses 0.05).
hidden: [32, 32]
activation: elu
epochs: 600
batch_size: 512
lr: 3.0e-3
weight_decay: 0.0
schedule: cosine           # constant | cosine
holdout: 0.1
