"""The recipes' config schemas (prorl_recipes.config): every recipe refuses an unknown key, a
wrong type and an out-of-range value at start, naming the key, within seconds."""
from __future__ import annotations

import importlib.util
import os
import re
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
from torchrl_prorl.evaluation import DRIFT_STDS
from torchrl_prorl.models import dynamics
from torchrl_prorl.policy import ACTIVATIONS, POLICIES, SEPARATE_NETWORK_POLICIES
from torchrl_prorl.sampling import VARIATIONS
from torchrl_prorl.tasks import TASKS
from torchrl_prorl.transforms.kde import BANDWIDTH_RULES
from torchrl_prorl.transforms.reliability import ESTIMATORS, NEXT_STATE_RULES

RECIPES = Path(__file__).resolve().parents[1] / "recipes"
CONF = RECIPES / "conf"

# (script, its config, the task it runs)
ENTRY_POINTS = [
    ("prorl.py", "prorl", "cartpole"),
    ("prorl.py", "prorl", "pendulum"),
    ("prorl.py", "prorl", "acrobot"),
    ("baseline.py", "baseline", "cartpole"),
    ("baseline.py", "baseline", "pendulum"),
    ("reference.py", "reference", "pendulum"),
    ("sac.py", "sac", "pendulum"),
]
IDS = [f"{name}-{task}" for _, name, task in ENTRY_POINTS]
# (kind, override, text the message must hold); every recipe has these settings
BAD = [
    ("unknown-key", "+evaluation.episode=3", "evaluation.episode"),
    ("unknown-key-no-plus", "evaluation.episode=3", "evaluation.episode"),
    ("wrong-type", "evaluation.map_size=big", "evaluation.map_size"),
    ("wrong-type-bool", "overwrite=maybe", "overwrite"),
    ("out-of-range", "seed=-1", "config 'seed' must be >= 0, got -1"),
    ("out-of-range-nested", "evaluation.map_size=1", "config 'evaluation.map_size' must be >= 2, got 1"),
]


def _compose(name: str, *overrides: str, conf: Path = CONF):
    with initialize_config_dir(str(conf), version_base="1.3"):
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
    assert config.VARIATIONS == VARIATIONS
    assert config.DRIFT_STDS == DRIFT_STDS


@pytest.mark.parametrize("name, task", [e[1:] for e in ENTRY_POINTS], ids=IDS)
def test_each_recipe_config_is_its_schema_and_its_defaults_make_a_valid_run(name, task):
    cfg = _compose(name, f"task={task}")
    assert OmegaConf.get_type(cfg).__name__.endswith("Config") and cfg.task == task
    assert not OmegaConf.missing_keys(cfg)
    config.check_settings(cfg)
    assert [rule(cfg) for rule in config.CROSS_RULES] == [None] * len(config.CROSS_RULES)


@pytest.mark.parametrize("schema", list(config.SCHEMAS.values()), ids=list(config.SCHEMAS))
def test_every_schema_carries_its_defaults(schema):
    """A schema alone is a whole config: the YAML files hold only what a task changes."""
    cfg = OmegaConf.structured(schema)
    assert not OmegaConf.missing_keys(cfg)
    assert cfg.evaluation.final_episodes == 1000 and cfg.seed == 0


def test_a_task_yaml_holds_only_what_differs_from_the_schema():
    """Each value a task's YAML sets differs from the default it replaces."""
    defaults = {
        "ppo": OmegaConf.structured(config.ProRLConfig),
        "prorl": OmegaConf.structured(config.ProRLConfig),
        "baseline": OmegaConf.structured(config.BaselineConfig),
        "reference": OmegaConf.structured(config.ReferenceConfig),
        "reliability": OmegaConf.structured(config.ReliabilityConfig),
        "evaluation": OmegaConf.structured(config.EvaluationConfig),
        "sac": OmegaConf.structured(config.SACConfig),
    }
    checked = 0
    for path in sorted((CONF / "tasks").glob("*/*.yaml")):
        if path.parent.name not in defaults:
            continue
        values = OmegaConf.load(path)
        for key in _leaves(values):
            default = OmegaConf.select(defaults[path.parent.name], key)
            assert OmegaConf.select(values, key) != default, f"{path.relative_to(CONF)}: {key} repeats its default"
            checked += 1
    assert checked >= 20


def _leaves(cfg, prefix: str = "") -> list[str]:
    out = []
    for key, value in cfg.items():
        if OmegaConf.is_dict(value):
            out += _leaves(value, f"{prefix}{key}.")
        else:
            out.append(f"{prefix}{key}")
    return out


def test_a_task_yaml_with_a_key_the_schema_lacks_is_refused_naming_the_key(tmp_path):
    import shutil

    conf = tmp_path / "conf"
    shutil.copytree(CONF, conf)
    with open(conf / "tasks" / "prorl" / "acrobot.yaml", "a") as f:
        f.write("collector:\n  total_frame: 30\n")  # a typo of total_frames
    with pytest.raises(Exception) as info:
        _compose("prorl", "task=acrobot", conf=conf)
    message = f"{info.value} {info.value.__cause__}"
    assert "collector.total_frame" in message and "tasks/prorl/acrobot" in message, message


def test_an_unknown_task_is_refused_naming_the_known_ones_before_torch_is_imported(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-X", "importtime", str(RECIPES / "prorl.py"), f"hydra.run.dir={tmp_path}", "task=hopper_v9"],
        capture_output=True, text=True, timeout=60,
    )
    assert proc.returncode != 0 and "task/hopper_v9" in proc.stderr
    listed = proc.stderr.split("Available options in 'task':", 1)[1].split("Config search path", 1)[0].split()
    assert listed == sorted(TASKS)
    assert not re.search(r"\|\s+torch(\.|$)", proc.stderr, re.MULTILINE)  # -X importtime: no torch module


def test_the_task_names_come_from_the_registry_without_torch():
    code = "import sys; from prorl_recipes import config; print(' '.join(config.TASKS), 'torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == [*sorted(TASKS), "False"]


@pytest.mark.parametrize("kind, override, needle", [b for b in BAD], ids=[b[0] for b in BAD])
@pytest.mark.parametrize("name, task", [e[1:] for e in ENTRY_POINTS], ids=IDS)
def test_a_bad_setting_is_refused_naming_its_key(name, task, kind, override, needle):
    with pytest.raises(Exception) as info:
        config.check_settings(_compose(name, f"task={task}", override))
    error = info.value
    message = f"{error} {error.__cause__}"  # Hydra's composition error holds OmegaConf's as cause
    assert needle in message, message


@pytest.mark.parametrize(
    "script, task, override, needle",
    [(script, task, *BAD[i % len(BAD)][1:]) for i, (script, _, task) in enumerate(ENTRY_POINTS)],
    ids=IDS,
)
def test_a_recipe_refuses_a_bad_setting_within_five_seconds(tmp_path, script, task, override, needle):
    start = time.monotonic()
    proc = subprocess.run(
        [sys.executable, str(RECIPES / script), f"hydra.run.dir={tmp_path}", f"task={task}", override],
        capture_output=True, text=True, env={**os.environ, "HYDRA_FULL_ERROR": "1"}, timeout=60,
    )
    elapsed = time.monotonic() - start
    assert proc.returncode != 0 and needle in proc.stderr, proc.stderr[-2000:]
    assert elapsed < 5, f"{script} took {elapsed:.1f} s to refuse {override}"
    assert not (tmp_path / "config.yaml").exists()


@pytest.mark.parametrize("backend", ["tensorboard", "wandb"])
def test_a_logger_whose_package_is_missing_is_refused_at_start(monkeypatch, backend):
    cfg = _compose("prorl", f"logger.backend={backend}")
    find_spec = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == backend else find_spec(name, *a))
    with pytest.raises(
        ValueError,
        match=rf"'logger.backend' is '{backend}' but the {backend} package is not installed",
    ):
        config.check_settings(cfg)


# (config, overrides, the message) of a training time variation that makes no valid run
BAD_VARIATIONS = [
    (
        "prorl",
        ["env.variation=sudden"],
        "config 'env.variation' must be one of ['static', 'drift', 'abrupt', 'mixed'], "
        "got 'sudden'",
    ),
    (
        "prorl",
        ["env.variation=drift", "env.drift_std=-0.1"],
        "config 'env.drift_std' must be finite and >= 0, got -0.1",
    ),
    ("prorl", ["env.variation=drift", "env.drift_std=nan"], "config 'env.drift_std' must be finite and >= 0, got nan"),
    (
        "baseline",
        ["env.variation=drift", "env.drift_std=inf"],
        "config 'env.drift_std' must be finite and >= 0, got inf",
    ),
    (
        "prorl",
        ["env.variation=drift", "env.drift_std=0.0"],
        "config 'env.drift_std' must be > 0 with env.variation drift",
    ),
    (
        "prorl",
        ["env.variation=abrupt", "env.change_step=200"],
        "config 'env.change_step' must be < 'env.max_steps' (200) with env.variation abrupt",
    ),
    (
        "baseline",
        ["env.variation=mixed", "env.change_step=250"],
        "config 'env.change_step' must be < 'env.max_steps' (200) with env.variation mixed",
    ),
    ("prorl", ["env.variation=abrupt", "env.change_step=0"], "config 'env.change_step' must be >= 1, got 0"),
    (
        "prorl",
        ["env.variation=mixed", "env.num_envs=2", "collector.frames_per_batch=400"],
        "config 'env.num_envs' must be >= 3 with env.variation mixed",
    ),
    ("baseline", ["method=nominal", "env.variation=drift"], "method nominal fixes every physics parameter"),
]


@pytest.mark.parametrize("name, overrides, needle", BAD_VARIATIONS, ids=[" ".join(b[1]) for b in BAD_VARIATIONS])
def test_a_training_variation_that_makes_no_valid_run_is_refused(name, overrides, needle):
    with pytest.raises(ValueError) as info:
        config.check_settings(_compose(name, "task=pendulum", *overrides))
    assert needle in str(info.value), str(info.value)


@pytest.mark.parametrize("name", ["prorl", "baseline", "sac"])
def test_a_time_varying_training_setting_passes_every_rule(name):
    for variation in ("drift", "abrupt", "mixed"):
        config.check_settings(_compose(name, "task=pendulum", f"env.variation={variation}", "env.change_step=50"))
