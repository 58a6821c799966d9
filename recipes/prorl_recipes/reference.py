"""Classical reference controllers under the learned controllers' validation (no learning).

``recipes/baselines/reference.py`` is the entry point (see ``config_reference.yaml`` and
:mod:`torchrl_prorl.controllers`). The oracle reads each
episode's true φ, which gymnasium's env does not carry, so its run skips the gymnasium check.
"""
from __future__ import annotations

import time
from pathlib import Path

import torch
from omegaconf import DictConfig

from torchrl_prorl import make_task
from torchrl_prorl._io import write_json
from torchrl_prorl.controllers import lqr_policy, swing_up_policy

from .config import check_settings
from .run import final_validation, save_config, scalars

CONTROLLERS = {"lqr": lqr_policy, "swing_up": swing_up_policy}


def run_reference(cfg: DictConfig, run_dir: Path) -> dict[str, float]:
    """Validates the reference controller ``cfg.controller`` in ``run_dir``; returns the metrics."""
    check_settings(cfg)
    if (run_dir / "metrics.json").exists() and not cfg.overwrite:
        raise FileExistsError(f"{str(run_dir)!r} already holds a run; pass overwrite=true to replace it")
    save_config(cfg, run_dir)
    torch.set_num_threads(cfg.threads)
    task = make_task(cfg.task)
    t_start = time.perf_counter()
    policy = CONTROLLERS[cfg.controller](task, oracle=cfg.oracle)
    metrics = final_validation(policy, task, cfg, run_dir, gym=not cfg.oracle)
    metrics["transitions/training"] = 0.0
    metrics["time/total_s"] = time.perf_counter() - t_start
    metrics = scalars("", metrics)
    write_json(metrics, run_dir / "metrics.json", indent=1, sort_keys=True)
    return metrics
