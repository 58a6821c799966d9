"""Doctest fixtures: the toy policies that the examples of torchrl_prorl's docstrings drive.

pytest runs ``--doctest-modules`` over the package; each example names these as given.
"""
from __future__ import annotations

import pytest
import torch
from tensordict.nn import TensorDictModule


def _cartpole_push(action: list[int]) -> TensorDictModule:
    """CartPole's policy taking the one-hot ``action`` at every step."""
    chosen = torch.tensor(action)
    return TensorDictModule(
        lambda obs: chosen.expand(*obs.shape[:-1], 2), in_keys=["observation"], out_keys=["action"]
    )


@pytest.fixture(autouse=True, scope="session")
def _doctest_policies(doctest_namespace: dict) -> None:
    doctest_namespace["push_right"] = _cartpole_push([0, 1])
    doctest_namespace["push_left"] = _cartpole_push([1, 0])
    # a zero torque for Pendulum (one action per observation)
    doctest_namespace["idle"] = TensorDictModule(
        lambda obs: obs[..., :1] * 0, in_keys=["observation"], out_keys=["action"]
    )
