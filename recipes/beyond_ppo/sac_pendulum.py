"""SAC on the PRO-RL training env: `python recipes/beyond_ppo/sac_pendulum.py [key=value ...]`.

The recipe is :mod:`prorl_recipes.sac`; its settings are ``config_sac_pendulum.yaml``.
"""
from __future__ import annotations

from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from prorl_recipes.config import check_settings


@hydra.main(config_path="..", config_name="beyond_ppo/config_sac_pendulum", version_base="1.3")
def main(cfg: DictConfig) -> None:
    check_settings(cfg, "pendulum")  # before torch is imported: a bad setting fails within a second
    from prorl_recipes.sac import run_sac
    from prorl_recipes.run import print_report

    run_dir = Path(HydraConfig.get().runtime.output_dir)
    metrics = run_sac(cfg, run_dir, "pendulum")
    print_report(metrics, "SAC pendulum", run_dir)


if __name__ == "__main__":
    main()
