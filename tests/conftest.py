"""Fixtures shared by the recipe tests."""
from __future__ import annotations

from pathlib import Path

import pytest

# The tiny budgets of the recipe smoke runs: one fixture per recipe, made of the blocks the
# recipes share (the validation, the data and the surrogate) and its own training budget.


@pytest.fixture
def tiny_validation() -> list[str]:
    """Overrides that make a recipe's final validation take seconds: checks of 8 and 16
    episodes, 2 on gymnasium, 3 x 3 reward maps of one episode a cell, a grid of 4 points of
    2 episodes; one thread."""
    return [
        "evaluation.episodes=8", "evaluation.final_episodes=16", "evaluation.gym_episodes=2",
        "evaluation.map_size=3", "evaluation.map_episodes_per_cell=1", "evaluation.grid_points=4",
        "evaluation.grid_episodes=2", "threads=1",
    ]


@pytest.fixture
def tiny_surrogate() -> list[str]:
    """Overrides that make the data and surrogate stages take seconds: 400 transitions, one
    epoch of batches of 64; two training envs of K = 8 realizations."""
    return [
        "data.n=400", "surrogate.epochs=1", "surrogate.batch_size=64", "env.num_envs=2",
        "env.num_realizations=8",
    ]


@pytest.fixture
def tiny_prorl(tiny_surrogate, tiny_validation) -> list[str]:
    """Overrides that make a PRO-RL recipe run in seconds: two iterations of 400 frames."""
    return [
        *tiny_surrogate, *tiny_validation, "collector.frames_per_batch=400",
        "collector.total_frames=800", "loss.ppo_epochs=1", "loss.mini_batch_size=200",
        "evaluation.every=2",
    ]


@pytest.fixture
def tiny_baseline(tiny_validation) -> list[str]:
    """Overrides that make a PPO baseline run in seconds: three iterations of 400 frames (EPOpt
    on every episode for the first)."""
    return [
        *tiny_validation, "env.num_envs=2", "collector.frames_per_batch=400",
        "collector.total_frames=1200", "loss.ppo_epochs=1", "loss.mini_batch_size=100",
        "epopt.warmup=1", "evaluation.every=1",
    ]


@pytest.fixture
def tiny_sac(tiny_surrogate, tiny_validation) -> list[str]:
    """Overrides that make a SAC run in seconds: four batches of 100 frames (the first random),
    5 updates of 64 transitions a batch, 32 x 32 networks; the CSV logger."""
    return [
        *tiny_surrogate, *tiny_validation, "network.hidden=[32,32]",
        "collector.frames_per_batch=100", "collector.total_frames=400",
        "collector.init_random_frames=100", "optim.batch_size=64", "optim.updates_per_batch=5",
        "evaluation.every=2", "logger.backend=csv",
    ]


class _WritesMarker:
    """Writes its path when unpickled, as a hostile file would run its code: ``Path.write_text``
    pickles by name, so any process that unpickles it calls it (no shell involved)."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def __reduce__(self):
        return (Path.write_text, (self.path, "ran"))


@pytest.fixture
def hostile_pickle(tmp_path) -> tuple[object, Path]:
    """An object whose unpickling writes a marker file, and the marker's path."""
    marker = tmp_path / "marker"
    return _WritesMarker(marker), marker
