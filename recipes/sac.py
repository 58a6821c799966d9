"""SAC on the PRO-RL training env: LHS data → surrogate → SAC on the reliability reward → validation.

    python recipes/sac.py                           # Pendulum
    python recipes/sac.py task=<name> [key=value ...]

The settings are ``conf/sac.yaml`` (their defaults: ``prorl_recipes.config.SACConfig``); the
recipe is :mod:`prorl_recipes.sac`'s, and it keeps no checkpoint (``resume=true`` is refused).
"""
from __future__ import annotations

import logging
import time
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig
from prorl_recipes.config import check_settings

log = logging.getLogger("sac")


@hydra.main(config_path="conf", config_name="sac", version_base="1.3")
def main(cfg: DictConfig) -> None:
    check_settings(cfg)  # before torch is imported: a bad setting fails within a second
    from prorl_recipes.prorl import make_dataset, make_surrogate, make_train_env
    from prorl_recipes.run import Stopwatch, finish_run, print_report, start_run
    from prorl_recipes.sac import make_sac, train_sac

    run_dir = Path(HydraConfig.get().runtime.output_dir)
    task, device = start_run(cfg, run_dir)
    t_start, clock = time.perf_counter(), Stopwatch()

    # 1-2. the real-simulator data and the surrogate fitted to it (PRO-RL's stages)
    log.info("stage 1/4: %d real-simulator transitions (%s)", cfg.data.n, cfg.data.source)
    with clock("data"):
        buffer, data_steps = make_dataset(cfg, task, run_dir)
    log.info("stage 2/4: surrogate training (%d epochs)", cfg.surrogate.epochs)
    with clock("fit"):
        model, surrogate_stats = make_surrogate(cfg, task, buffer, run_dir, device)

    # 3. the training env: the surrogate under the reliability reward (PRO-RL's)
    log.info("stage 3/4: SAC on the surrogate, K=%d realizations per step", cfg.env.num_realizations)
    train_env = make_train_env(cfg, task, model, device)

    # 4-5. the actor, the Q networks and SAC's loss; the off-policy loop
    actor, loss, target_update = make_sac(cfg, task, device)
    counts = train_sac(cfg, task, train_env, actor, loss, target_update, run_dir, device)

    # 6. validation on the exact simulator and on gymnasium
    log.info("stage 4/4: validation")
    extra = {**surrogate_stats, "transitions/lhs": float(cfg.data.n),
             "transitions/training": float(data_steps), **counts}
    metrics = finish_run(cfg, task, actor, run_dir, t_start, extra, clock)
    print_report(metrics, f"SAC {cfg.task}", run_dir)


if __name__ == "__main__":
    main()
