"""PRO-RL on Acrobot: `python recipes/prorl/acrobot.py [key=value ...]` (see config_acrobot.yaml)."""
from __future__ import annotations

from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from prorl_recipes.config import check_settings


@hydra.main(config_path="..", config_name="prorl/config_acrobot", version_base="1.3")
def main(cfg: DictConfig) -> None:
    check_settings(cfg, "acrobot")  # before torch is imported: a bad setting fails within a second
    from prorl_recipes.prorl import run_prorl
    from prorl_recipes.run import print_report

    run_dir = Path(HydraConfig.get().runtime.output_dir)
    metrics = run_prorl(cfg, run_dir, "acrobot")
    print_report(metrics, "PRO-RL acrobot", run_dir)


if __name__ == "__main__":
    main()
