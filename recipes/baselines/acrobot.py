"""PPO baselines on Acrobot: `python recipes/baselines/acrobot.py method=nominal|dr|epopt [key=value ...]`."""
from __future__ import annotations

from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from prorl_recipes.config import check_settings


@hydra.main(config_path="..", config_name="baselines/config_acrobot", version_base="1.3")
def main(cfg: DictConfig) -> None:
    check_settings(cfg, "acrobot")  # before torch is imported: a bad setting fails within a second
    from prorl_recipes.baselines import run_baseline
    from prorl_recipes.run import print_report

    run_dir = Path(HydraConfig.get().runtime.output_dir)
    metrics = run_baseline(cfg, run_dir, "acrobot")
    print_report(metrics, f"PPO baseline '{cfg.method}' acrobot", run_dir)


if __name__ == "__main__":
    main()
