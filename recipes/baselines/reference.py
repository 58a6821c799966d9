"""Classical reference controllers under the learned controllers' validation (no learning).

`python recipes/baselines/reference.py task=cartpole controller=lqr` and
`python recipes/baselines/reference.py task=pendulum controller=swing_up [oracle=true]`
(see config_reference.yaml and :mod:`torchrl_prorl.controllers`). The oracle reads each
episode's true φ, which gymnasium's env does not carry, so its run skips the gymnasium check.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import hydra
import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from common import _scalars, check_config, check_settings, default_config, final_validation, print_report  # noqa: E402

from torchrl_prorl import make_task  # noqa: E402
from torchrl_prorl.controllers import lqr_policy, swing_up_policy  # noqa: E402

CONTROLLERS = {"lqr": lqr_policy, "swing_up": swing_up_policy}


@hydra.main(config_path="..", config_name="baselines/config_reference", version_base="1.3")
def main(cfg: DictConfig) -> None:
    run_dir = Path(HydraConfig.get().runtime.output_dir)
    check_config(cfg, default_config())
    check_settings(cfg)
    if cfg.controller not in CONTROLLERS:
        raise ValueError(f"controller must be one of {sorted(CONTROLLERS)}, got {cfg.controller!r}")
    if (run_dir / "metrics.json").exists() and not cfg.overwrite:
        raise FileExistsError(f"{str(run_dir)!r} already holds a run; pass overwrite=true to replace it")
    OmegaConf.save(cfg, run_dir / "config.yaml", resolve=True)
    torch.set_num_threads(cfg.threads)
    task = make_task(cfg.task)
    t_start = time.perf_counter()
    policy = CONTROLLERS[cfg.controller](task, oracle=cfg.oracle)
    metrics = final_validation(policy, task, cfg, run_dir, gym=not cfg.oracle)
    metrics["transitions/training"] = 0.0
    metrics["time/total_s"] = time.perf_counter() - t_start
    metrics = _scalars("", metrics)
    (run_dir / "metrics.json").write_text(json.dumps(metrics, indent=1, sort_keys=True))
    print_report(metrics, f"reference {cfg.controller}{' (oracle)' if cfg.oracle else ''} {cfg.task}", run_dir)


if __name__ == "__main__":
    main()
