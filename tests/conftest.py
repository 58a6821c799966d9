"""Fixtures shared by the recipe tests."""
from __future__ import annotations

import pytest


@pytest.fixture
def tiny_prorl() -> list[str]:
    """Overrides that make a PRO-RL recipe run in seconds: two iterations of 400 frames."""
    return [
        "data.n=400", "surrogate.epochs=1", "surrogate.batch_size=64", "env.num_envs=2",
        "env.num_realizations=8", "collector.frames_per_batch=400", "collector.total_frames=800",
        "loss.ppo_epochs=1", "loss.mini_batch_size=200", "evaluation.every=2",
        "evaluation.episodes=8", "evaluation.final_episodes=16", "evaluation.gym_episodes=2",
        "evaluation.map_size=2", "evaluation.map_episodes_per_cell=1", "threads=1",
    ]
