"""PRO-RL on CartPole: `python recipes/prorl/cartpole.py [key=value ...]` (see config_cartpole.yaml)."""
from __future__ import annotations

from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig
from utils_prorl import run_prorl

from common import default_config, print_report


@hydra.main(config_path="..", config_name="prorl/config_cartpole", version_base="1.3")
def main(cfg: DictConfig) -> None:
    run_dir = Path(HydraConfig.get().runtime.output_dir)
    metrics = run_prorl(cfg, run_dir, defaults=default_config())
    print_report(metrics, "PRO-RL cartpole", run_dir)


if __name__ == "__main__":
    main()
