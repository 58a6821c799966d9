"""The PPO baselines: PRO-RL's PPO on the exact probabilistic env, with the task reward.

    python recipes/baseline.py                      # domain randomization on CartPole
    python recipes/baseline.py task=pendulum method=nominal|dr|epopt [key=value ...]

The settings are ``conf/baseline.yaml`` (their defaults: ``prorl_recipes.config.BaselineConfig``);
every training frame is a real-simulator transition.
"""
from __future__ import annotations

import logging

from omegaconf import DictConfig
from prorl_recipes.config import recipe_main

log = logging.getLogger("baselines")


@recipe_main("baseline")
def main(cfg: DictConfig) -> None:
    from prorl_recipes.baselines import epopt_selection, make_exact_env
    from prorl_recipes.ppo import make_models, train_ppo, training_frames
    from prorl_recipes.run import finish_run, print_report, start_run

    run = start_run(cfg)
    task, device, run_dir = run.task, run.device, run.dir
    name = f"PPO baseline '{cfg.method}' {cfg.task}"

    # 1-3. no data and no surrogate: the training env is the exact simulator under Φ (nominal:
    # at its mean) with the task reward scaled to unit range
    log.info("PPO '%s' on the exact env, %d real-simulator frames", cfg.method, cfg.collector.total_frames)
    train_env = make_exact_env(cfg, task, device)

    # 4-5. the actor-critic and the PPO loop (EPOpt: on the worst episodes of each batch)
    models = make_models(cfg, task, device)
    select = epopt_selection(cfg)
    actor = train_ppo(cfg, task, train_env, models, run_dir, device, name=cfg.method, clock=run.clock, select=select)
    if actor is None:  # checkpoint.stop_after stopped the run early
        return print_report({}, name, run_dir)

    # 6. validation on the exact simulator and on gymnasium
    frames = float(training_frames(cfg))
    extra = {"transitions/training": frames, "train/frames": frames}
    metrics = finish_run(cfg, run, actor, extra)
    print_report(metrics, name, run_dir)


if __name__ == "__main__":
    main()
