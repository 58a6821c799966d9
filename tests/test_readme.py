"""The README's "Composing the parts" example runs as written, with the settings of the PRO-RL
CartPole recipe that its comment names."""
from __future__ import annotations

import re
from pathlib import Path

import prorl_recipes.config  # noqa: F401  (registers the recipes' schemas with Hydra)
import torch
from hydra import compose, initialize_config_dir

ROOT = Path(__file__).resolve().parents[1]


def _example() -> str:
    section = (ROOT / "README.md").read_text().split("## Composing the parts", 1)[1]
    return re.search(r"```python\n(.*?)```", section, re.DOTALL).group(1)


def test_the_composition_example_runs_with_the_cartpole_recipes_settings():
    code = _example()
    with initialize_config_dir(str(ROOT / "recipes" / "conf"), version_base="1.3"):
        cfg = compose("prorl", overrides=["task=cartpole"])
    fit = dict(re.findall(r"(\w+)=([\w.\"-]+)", code.split("model.fit(", 1)[1].split(")")[0]))
    assert {k: fit[k] for k in ("epochs", "batch_size", "weight_decay")} == {
        k: str(cfg.surrogate[k]) for k in ("epochs", "batch_size", "weight_decay")
    }
    assert float(fit["lr"]) == cfg.surrogate.lr and fit["schedule"].strip('"') == cfg.surrogate.schedule

    scope: dict = {}
    exec(compile(code, "README.md (Composing the parts)", "exec"), scope)  # noqa: S102  (the point)
    env = scope["env"]
    assert len(scope["buffer"]) == cfg.data.n
    assert env.base_env.batch_size == torch.Size([cfg.env.num_envs])
    assert env.base_env.num_realizations == cfg.env.num_realizations
    reward = env.rollout(3, break_when_any_done=False)["next", "reward"]
    assert reward.shape == (cfg.env.num_envs, 3, 1)
    assert bool(((reward >= 0) & (reward <= 1)).all())  # the reliability: a fraction of the K
