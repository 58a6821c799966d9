"""Fixtures shared by the recipe tests."""
from __future__ import annotations

from pathlib import Path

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
