"""The analysis in benchmarks/pendulum_failures.py: the true-φ swap and the breakdown's bins."""
from __future__ import annotations

import runpy
from pathlib import Path

import pytest
import torch
from tensordict import TensorDict

from torchrl_prorl.controllers import swing_up_policy
from torchrl_prorl.policy import make_actor_critic
from torchrl_prorl.tasks import Pendulum

FAILURES = runpy.run_path(str(Path(__file__).resolve().parents[1] / "benchmarks" / "pendulum_failures.py"))


def test_true_phi_replaces_the_estimate_by_the_episodes_log_phi():
    actor, _ = make_actor_critic(Pendulum(), policy="osi", window=4)
    params = TensorDict(m=torch.tensor([0.5, 2.0]), l=torch.tensor([1.0, 0.3]), g=torch.tensor([9.0, 11.0]), batch_size=[2])
    td = TensorDict(observation=torch.zeros(2, 3), is_init=torch.ones(2, 1, dtype=torch.bool), params=params, batch_size=[2])
    out = FAILURES["with_true_phi"](actor)(td.clone())
    expected = torch.stack([params["m"], params["l"], params["g"]], -1).log()
    assert torch.equal(out["phi_estimate"], expected)
    assert not torch.equal(actor(td.clone())["phi_estimate"], expected)  # the learned estimate differs
    assert out["action"].shape == (2, 1)
    with pytest.raises(ValueError, match="needs an 'osi' policy"):
        FAILURES["with_true_phi"](make_actor_critic(Pendulum())[0])


def test_breakdown_bins_partition_the_episodes():
    task = Pendulum()
    out = FAILURES["breakdown"](swing_up_policy(task, oracle=True), task, 40, 3)
    bins = [k for k in out if k.startswith("episodes_l[")]
    assert sum(out[k] for k in bins) == 40
    heavy = out["episodes_heavy"]
    mixed = (heavy * out["success_heavy"] + (40 - heavy) * out["success_light"]) / 40
    assert mixed == pytest.approx(out["success"])
    assert 0 <= out["heavy_median_first_in_step"] <= out["heavy_median_settle_step"] <= 200
