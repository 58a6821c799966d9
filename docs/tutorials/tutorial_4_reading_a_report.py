"""
Reading a robustness report
===========================

A PRO-RL run ends with a validation report (``metrics.json`` and the plots of a recipe run):
success rates under sampled φ, a certificate, reward maps over pairs of parameters, and the
same checks when φ changes during the episode. This tutorial produces each part with
:mod:`torchrl_prorl.evaluation` and says how to read it.

To keep it quick, the policies are two hand-written linear controllers of CartPole, pushing
right when ``k · observation > 0``: a balanced one, and one that reacts strongly to the cart's
position and speed. A trained policy (:func:`~torchrl_prorl.load_policy`) is read the same way.
"""

# %%
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import torch
from tensordict.nn import TensorDictModule

from torchrl_prorl import CartPole
from torchrl_prorl.evaluation import (
    clopper_pearson_lower,
    plot_returns,
    plot_reward_map,
    reward_map,
    run_episodes,
    validate,
)

torch.set_num_threads(1)
task = CartPole()
out = Path(tempfile.mkdtemp())


def linear_controller(gains):
    """Pushes right (one-hot ``[0, 1]``) when ``gains · (x, x_dot, theta, theta_dot) > 0``."""
    gains = torch.tensor(gains)
    return TensorDictModule(
        lambda obs: torch.nn.functional.one_hot((obs @ gains > 0).long(), 2),
        ["observation"],
        ["action"],
    )


policies = {
    "balanced": linear_controller([0.05, 0.1, 1.0, 0.2]),
    "cart-heavy": linear_controller([0.1, 0.3, 1.0, 0.3]),
}

# %%
# The validation
# --------------
# :func:`~torchrl_prorl.evaluation.validate` runs each ``(variation, episodes)`` check as one
# batch on the exact simulator, each episode under its own φ drawn from Φ, plus episodes on
# gymnasium's own ``CartPole-v1`` with φ applied. Success is the paper's: at least 195 of 200
# steps. Read ``success_rate`` first, then the tail of the returns (``return_p5``, the 5th
# percentile, and ``return_min``): a mean can hide a few catastrophic realizations.
checks = [("static", 300), ("drift", 300), ("abrupt", 300)]
reports = {name: validate(p, task, checks=checks, gym_episodes=30, seed=0) for name, p in policies.items()}
keys = [
    "static_300/success_rate", "static_300/return_p5", "static_300/return_min",
    "drift_300/success_rate", "abrupt_300/success_rate", "gym_30/success_rate",
    "certificate/reliability_lower",
]
print(f"{'':32s}" + "".join(f"{name:>12s}" for name in reports))
for key in keys:
    print(f"{key:32s}" + "".join(f"{r[key]:12.3f}" for r in reports.values()))
for report in reports.values():
    assert 0 <= report["certificate/reliability_lower"] <= report["static_300/success_rate"] <= 1

# %%
# The certificate
# ---------------
# ``certificate/reliability_lower`` is the one-sided 95% Clopper-Pearson lower bound of the
# success probability under Φ, from the largest static check: if k of n independent episodes
# succeed, the true probability is at least that bound with 95% confidence. It depends on n as
# much as on k, so a perfect record on few episodes certifies little:
for n in (30, 100, 300, 1000, 3000):
    print(f"{n:5d}/{n:<5d} successes -> reliability >= {clopper_pearson_lower(n, n):.4f}")
assert clopper_pearson_lower(1000, 1000) > clopper_pearson_lower(100, 100)

# %%
# The returns
# -----------
# :func:`~torchrl_prorl.evaluation.plot_returns` draws the histogram of a check's returns with
# the success threshold; every figure of the report is written to a PNG like this one.
path = plot_returns(run_episodes(policies["cart-heavy"], task, episodes=300, seed=0), task, out / "returns.png")
fig, ax = plt.subplots(figsize=(5, 3.5))
ax.imshow(plt.imread(path))
ax.set_axis_off()

# %%
# Reward maps
# -----------
# A success rate says how often; a reward map says where. :func:`~torchrl_prorl.evaluation.reward_map`
# runs the policy on a grid of two physics parameters (nominal ± 3 σ, the others nominal) and
# marks each cell that passes (mean return ≥ 195). Sampled φ rarely reaches the edges of the
# grid, so a map can show failures that a 100% success rate hides. The recipe maps CartPole's
# (masscart, masspole) and (pole_length, gravity), with 21 × 21 cells.
maps = {
    name: reward_map(p, task, "pole_length", "gravity", n=9, episodes_per_cell=2, seed=0)
    for name, p in policies.items()
}
fig, axes = plt.subplots(1, 2, figsize=(10, 4))
for ax, (name, grid) in zip(axes, maps.items()):
    assert grid.mean_return.shape == (9, 9) and grid.passing.dtype == torch.bool
    ax.imshow(plt.imread(plot_reward_map(grid, out / f"map_{name}.png", title=name)))
    ax.set_axis_off()
    print(f"{name}: {100 * grid.fraction_passing:.0f}% of cells pass")
fig.tight_layout()

# %%
# The map's arrays are indexed ``[i_x, i_y]``; the failing cells name the physics the policy
# does not cover.
grid = maps["cart-heavy"]
failing = (~grid.passing).nonzero().tolist()
print("cart-heavy fails at (pole_length, gravity) =",
      [(round(grid.x_values[i].item(), 2), round(grid.y_values[j].item(), 2)) for i, j in failing[:6]])

# %%
# Time-varying physics
# --------------------
# The ``drift`` check moves φ by a random walk during the episode (0.05 σ per step, clipped to
# each parameter's interval), ``abrupt`` redraws it once at step 100. Recording ``"params"`` shows
# what each episode met; a policy that is robust to static φ but not to drift reacts to changes
# it was never trained on.
drift = run_episodes(policies["balanced"], task, episodes=6, variation="drift", seed=3, record=("state", "params"))
abrupt = run_episodes(policies["balanced"], task, episodes=6, variation="abrupt", seed=3, record=("state", "params"))
assert drift.trajectory["params", "pole_length"].shape == (6, task.horizon)
fig, axes = plt.subplots(1, 2, figsize=(9, 3), sharey=True)
for ax, (label, result) in zip(axes, (("drift", drift), ("abrupt", abrupt))):
    ax.plot(result.trajectory["params", "pole_length"].T)
    ax.set_xlabel("step")
    ax.set_title(label)
axes[0].set_ylabel("pole length [m]")
fig.tight_layout()
