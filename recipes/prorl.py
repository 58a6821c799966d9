"""PRO-RL: LHS data → surrogate → PPO on the reliability reward → validation.

    python recipes/prorl.py                         # CartPole
    python recipes/prorl.py task=pendulum [key=value ...]

The settings are ``conf/prorl.yaml`` (their defaults: ``prorl_recipes.config.ProRLConfig``).
"""
from __future__ import annotations

import logging

from omegaconf import DictConfig
from prorl_recipes.config import recipe_main

log = logging.getLogger("prorl")


@recipe_main("prorl")
def main(cfg: DictConfig) -> None:
    from prorl_recipes.ppo import make_models, train_ppo, training_frames
    from prorl_recipes.prorl import fit_surrogate, make_train_env
    from prorl_recipes.run import finish_run, print_report, start_run

    run = start_run(cfg)
    task, device, run_dir = run.task, run.device, run.dir
    exact = cfg.env.simulator == "exact"

    # 1-2. the real-simulator data and the surrogate fitted to it (none on the exact physics,
    # whose K realizations a step are real-simulator transitions too: what the surrogate costs)
    model, surrogate_stats, data_steps = (None, {}, 0) if exact else fit_surrogate(cfg, run)

    # 3. the training env: the surrogate (or the exact physics) under the reliability reward
    log.info("stage 3/4: PPO on the %s, K=%d", "exact simulator" if exact else "surrogate", cfg.env.num_realizations)
    train_env = make_train_env(cfg, task, model, device)

    # 4-5. the actor-critic and the PPO loop
    models = make_models(cfg, task, device)
    actor = train_ppo(cfg, task, train_env, models, run_dir, device, name="PRO-RL", clock=run.clock)
    if actor is None:  # checkpoint.stop_after stopped the run early
        return print_report({}, f"PRO-RL {cfg.task}", run_dir)

    # 6. validation on the exact simulator and on gymnasium
    log.info("stage 4/4: validation")
    frames = training_frames(cfg)
    extra = {
        **surrogate_stats,
        "transitions/lhs": 0.0 if exact else float(cfg.data.n),
        # the exact env steps every env's own state and K realizations; the surrogate's data
        # took data.n steps, and data.source=visited also those of the rollouts it does not keep
        "transitions/training": float(frames * (1 + cfg.env.num_realizations)) if exact else float(data_steps),
        "train/frames": float(frames),
    }
    metrics = finish_run(cfg, run, actor, extra)
    print_report(metrics, f"PRO-RL {cfg.task}", run_dir)


if __name__ == "__main__":
    main()
