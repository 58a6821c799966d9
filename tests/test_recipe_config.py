"""The recipes' config schemas (prorl_recipes.config): every recipe refuses an unknown key, a
wrong type and an out-of-range value at start, naming the key, within seconds."""
from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from prorl_recipes import config
from prorl_recipes.reference import CONTROLLERS
from torchrl_prorl.data import SOURCES
from torchrl_prorl.models import dynamics
from torchrl_prorl.policy import ACTIVATIONS, POLICIES, SEPARATE_NETWORK_POLICIES
from torchrl_prorl.tasks import TASKS
from torchrl_prorl.transforms.kde import BANDWIDTH_RULES
from torchrl_prorl.transforms.reliability import ESTIMATORS, NEXT_STATE_RULES

RECIPES = Path(__file__).resolve().parents[1] / "recipes"

# (script, its config, the task its settings are for; None: any)
ENTRY_POINTS = [
    ("prorl/cartpole.py", "prorl/config_cartpole", "cartpole"),
    ("prorl/pendulum.py", "prorl/config_pendulum", "pendulum"),
    ("baselines/cartpole.py", "baselines/config_cartpole", "cartpole"),
    ("baselines/pendulum.py", "baselines/config_pendulum", "pendulum"),
    ("baselines/reference.py", "baselines/config_reference", None),
    ("beyond_ppo/sac_pendulum.py", "beyond_ppo/config_sac_pendulum", "pendulum"),
]
# (kind, override, text the message must hold); every recipe has these settings
BAD = [
    ("unknown-key", "+evaluation.episode=3", "evaluation.episode"),
    ("unknown-key-no-plus", "evaluation.episode=3", "evaluation.episode"),
    ("wrong-type", "evaluation.map_size=big", "evaluation.map_size"),
    ("wrong-type-bool", "overwrite=maybe", "overwrite"),
    ("out-of-range", "seed=-1", "config 'seed' must be >= 0, got -1"),
    ("out-of-range-nested", "evaluation.map_size=1", "config 'evaluation.map_size' must be >= 2, got 1"),
]


def _compose(name: str, *overrides: str):
    with initialize_config_dir(str(RECIPES), version_base="1.3"):
        return compose(name, overrides=list(overrides))


def test_the_schema_choices_are_the_library_tables():
    """The schema names the library's choices so that it needs no torchrl: they must agree."""
    assert set(config.TASKS) == set(TASKS)
    assert set(config.SOURCES) == set(SOURCES)
    assert set(config.SURROGATE_ACTIVATIONS) == set(dynamics.ACTIVATIONS)
    assert set(config.SCHEDULES) == set(dynamics.SCHEDULES)
    assert set(config.ACTIVATIONS) == set(ACTIVATIONS)
    assert set(config.POLICIES) == set(POLICIES)
    assert set(config.SEPARATE_NETWORK_POLICIES) == set(SEPARATE_NETWORK_POLICIES)
    assert set(config.ESTIMATORS) == set(ESTIMATORS)
    assert set(config.NEXT_STATE_RULES) == set(NEXT_STATE_RULES)
    assert set(config.BANDWIDTH_RULES) == set(BANDWIDTH_RULES)
    assert set(config.CONTROLLERS) == set(CONTROLLERS)


@pytest.mark.parametrize("name, recipe_task", [e[1:] for e in ENTRY_POINTS], ids=[e[1] for e in ENTRY_POINTS])
def test_each_recipe_config_is_its_schema_with_every_value_set(name, recipe_task):
    cfg = _compose(name)
    assert OmegaConf.get_type(cfg).__name__.endswith("Config")
    assert not OmegaConf.missing_keys(cfg)  # the YAML sets every setting of the schema
    config.check_settings(cfg, recipe_task)  # the defaults make a valid run


@pytest.mark.parametrize("kind, override, needle", [b for b in BAD], ids=[b[0] for b in BAD])
@pytest.mark.parametrize("name, recipe_task", [e[1:] for e in ENTRY_POINTS], ids=[e[1] for e in ENTRY_POINTS])
def test_a_bad_setting_is_refused_naming_its_key(name, recipe_task, kind, override, needle):
    with pytest.raises(Exception) as info:
        config.check_settings(_compose(name, override), recipe_task)
    error = info.value
    message = f"{error} {error.__cause__}"  # Hydra's composition error holds OmegaConf's as cause
    assert needle in message, message


@pytest.mark.parametrize(
    "script, override, needle",
    [(script, *BAD[i % len(BAD)][1:]) for i, (script, _, _) in enumerate(ENTRY_POINTS)],
    ids=[script for script, _, _ in ENTRY_POINTS],
)
def test_a_recipe_refuses_a_bad_setting_within_five_seconds(tmp_path, script, override, needle):
    start = time.monotonic()
    proc = subprocess.run(
        [sys.executable, str(RECIPES / script), f"hydra.run.dir={tmp_path}", override],
        capture_output=True, text=True, env={**os.environ, "HYDRA_FULL_ERROR": "1"}, timeout=60,
    )
    elapsed = time.monotonic() - start
    assert proc.returncode != 0 and needle in proc.stderr, proc.stderr[-2000:]
    assert elapsed < 5, f"{script} took {elapsed:.1f} s to refuse {override}"
    assert not (tmp_path / "config.yaml").exists()


@pytest.mark.parametrize("backend", ["tensorboard", "wandb"])
def test_a_logger_whose_package_is_missing_is_refused_at_start(monkeypatch, backend):
    cfg = _compose("prorl/config_cartpole", f"logger.backend={backend}")
    find_spec = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == backend else find_spec(name, *a))
    with pytest.raises(ValueError, match=rf"'logger.backend' is '{backend}' but the {backend} package is not installed"):
        config.check_settings(cfg, "cartpole")
