"""The README's "Composing the parts" example runs as written, with the settings of the PRO-RL
CartPole recipe that its comment names."""
from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import prorl_recipes.config  # noqa: F401  (registers the recipes' schemas with Hydra)
import torch
from hydra import compose, initialize_config_dir

from torchrl_prorl.tasks.registry import TASK_PATHS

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


RESULTS = ROOT / "docs" / "results"


def _readme_tables() -> dict[str, list[list[str]]]:
    """The README's results tables by task: the table after each bold task name, as cells."""
    text = (ROOT / "README.md").read_text().split("## Results", 1)[1].split("\n## ", 1)[0]
    found = re.findall(r"^\*\*(\w+)\*\*[\s\S]*?\n\n((?:\|.*\|\n)+)", text, re.MULTILINE)
    # a bold name is the task's, capitalised without its underscores ("InvertedPendulum")
    names = {name.replace("_", ""): name for name in TASK_PATHS}
    return {names[task.lower()]: [[c.strip() for c in line.strip("|").split(" | ")]
                           for line in table.splitlines() if not line.startswith("|---")]
            for task, table in found}


def test_the_results_tables_carry_the_figures_of_the_docs_results():
    sys.path.insert(0, str(ROOT / "docs" / "_ext"))
    import results_tables

    keys = {header: key for key, (header, _) in results_tables.HEADERS.items()}
    tables = _readme_tables()
    assert set(tables) == {"pendulum", "cartpole", "acrobot", "inverted_pendulum",
                           "inverted_double_pendulum", "hopper", "half_cheetah"}
    studies = [json.loads(p.read_text()) for p in sorted(RESULTS.glob("*.json"))]
    for task, lines in tables.items():
        header, rows = lines[0], [cells[0] for cells in lines[1:]]
        candidates = [s for s in studies if not any(e.get("group") for e in s["rows"])
                      and {e["row"] for e in s["rows"] if e["task"] == task} >= set(rows)]
        assert candidates, f"no study in docs/results holds the rows {rows} of the README's {task} table"
        expected = [results_tables.tables(s, task, [keys[h] for h in header[2:]], rows)[task]
                    for s in candidates]
        assert lines in expected, f"the README's {task} table differs from the docs' figures"
