"""PPO baselines on CartPole: `python recipes/baselines/cartpole.py method=nominal|dr|epopt [key=value ...]`."""
from __future__ import annotations

from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig
from utils_baselines import run_baseline

from common import default_config, print_report


@hydra.main(config_path="..", config_name="baselines/config_cartpole", version_base="1.3")
def main(cfg: DictConfig) -> None:
    run_dir = Path(HydraConfig.get().runtime.output_dir)
    metrics = run_baseline(cfg, run_dir, defaults=default_config())
    print_report(metrics, f"PPO baseline '{cfg.method}' cartpole", run_dir)


if __name__ == "__main__":
    main()
