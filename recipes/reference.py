"""Classical reference controllers under the learned controllers' validation (no learning).

    python recipes/reference.py                       # CartPole's LQR
    python recipes/reference.py task=pendulum [controller=swing_up] [oracle=true]

The settings are ``conf/reference.yaml`` (their defaults: ``prorl_recipes.config.ReferenceConfig``).
The oracle reads each episode's true φ, which gymnasium's env does not carry, so its run skips
the gymnasium check.
"""
from __future__ import annotations

import time
from pathlib import Path

from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig
from prorl_recipes.config import recipe_main


@recipe_main("reference")
def main(cfg: DictConfig) -> None:
    import torch
    from prorl_recipes.reference import CONTROLLERS
    from prorl_recipes.run import final_validation, print_report, save_config, scalars

    from torchrl_prorl import make_task
    from torchrl_prorl._io import write_json

    run_dir = Path(HydraConfig.get().runtime.output_dir)
    if (run_dir / "metrics.json").exists() and not cfg.overwrite:
        raise FileExistsError(f"{str(run_dir)!r} already holds a run; pass overwrite=true to replace it")
    save_config(cfg, run_dir)
    torch.set_num_threads(cfg.threads)
    task = make_task(cfg.task)
    t_start = time.perf_counter()

    # the controller (no data, no surrogate, no training), then the validation
    policy = CONTROLLERS[cfg.controller](task, oracle=cfg.oracle)
    metrics = final_validation(policy, task, cfg, run_dir, gym=not cfg.oracle)
    metrics["transitions/training"] = 0.0
    metrics["time/total_s"] = time.perf_counter() - t_start
    metrics = scalars("", metrics)
    write_json(metrics, run_dir / "metrics.json", indent=1, sort_keys=True)
    print_report(metrics, f"reference {cfg.controller}{' (oracle)' if cfg.oracle else ''} {cfg.task}", run_dir)


if __name__ == "__main__":
    main()
