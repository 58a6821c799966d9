"""Classical reference controllers under the learned controllers' validation (no learning).

`python recipes/baselines/reference.py task=cartpole controller=lqr` and
`python recipes/baselines/reference.py task=pendulum controller=swing_up [oracle=true]`
(see config_reference.yaml and :mod:`prorl_recipes.reference`). The oracle reads each
episode's true φ, which gymnasium's env does not carry, so its run skips the gymnasium check.
"""
from __future__ import annotations

from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from prorl_recipes.config import check_settings


@hydra.main(config_path="..", config_name="baselines/config_reference", version_base="1.3")
def main(cfg: DictConfig) -> None:
    check_settings(cfg, None)  # before torch is imported: a bad setting fails within a second
    from prorl_recipes.reference import run_reference
    from prorl_recipes.run import print_report

    run_dir = Path(HydraConfig.get().runtime.output_dir)
    metrics = run_reference(cfg, run_dir)
    print_report(metrics, f"reference {cfg.controller}{' (oracle)' if cfg.oracle else ''} {cfg.task}", run_dir)


if __name__ == "__main__":
    main()
