"""SAC on the PRO-RL training env: LHS data → surrogate → SAC on the reliability reward → validation.

    python recipes/sac.py                           # Pendulum
    python recipes/sac.py task=<name> [key=value ...]

The settings are ``conf/sac.yaml`` (their defaults: ``prorl_recipes.config.SACConfig``); the
recipe is :mod:`prorl_recipes.sac`'s, and it keeps no checkpoint (``resume=true`` is refused).
"""
from __future__ import annotations

import logging

from omegaconf import DictConfig
from prorl_recipes.config import recipe_main

log = logging.getLogger("sac")


@recipe_main("sac")
def main(cfg: DictConfig) -> None:
    from prorl_recipes.prorl import fit_surrogate, make_train_env
    from prorl_recipes.run import finish_run, print_report, start_run
    from prorl_recipes.sac import make_sac, train_sac

    run = start_run(cfg)
    task, device, run_dir = run.task, run.device, run.dir

    # 1-2. the real-simulator data and the surrogate fitted to it (PRO-RL's stages)
    model, surrogate_stats, data_steps = fit_surrogate(cfg, run)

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
    metrics = finish_run(cfg, run, actor, extra)
    print_report(metrics, f"SAC {cfg.task}", run_dir)


if __name__ == "__main__":
    main()
