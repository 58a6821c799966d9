"""GAE's critic values from one pass over a batch's distinct inputs (PPO's fast path).

A speed path that reaches into TorchRL's GAE from outside: the values are written where
TorchRL's ``GAE(value_network=None)`` reads them. It stays because it halves the critic's rows
and shortened a Pendulum update from 1.797 s to 1.504 s (``docs/performance.rst``); the tests
``tests/test_training.py::test_advantages_*`` hold it to TorchRL's own GAE, bit for bit.
"""
from __future__ import annotations

from typing import NamedTuple

import torch
from tensordict import TensorDictBase
from torch import nn

__all__: list[str] = []

#: the critic runs on a multiple of this many rows (see :func:`_distinct_inputs`)
_ROWS = 16


class _DistinctInputs(NamedTuple):
    """A batch's distinct critic inputs, from :func:`_distinct_inputs`.

    Attributes:
        rows: the frames' inputs, then the ``evaluated`` next inputs of ``fresh``, then padding.
        fresh: ``[*B, T]``, the steps whose next inputs are evaluated.
        same: ``[*B, T - 1]``, the steps whose next inputs are the following frame's.
        evaluated: how many steps ``fresh`` marks.
    """

    rows: TensorDictBase
    fresh: torch.Tensor
    same: torch.Tensor
    evaluated: int


def _distinct_inputs(in_keys: list, batch: TensorDictBase) -> _DistinctInputs | None:
    """The critic inputs of ``batch`` that GAE needs, each once, or ``None`` where they are not
    found that way: a ``"time"`` dim not last, or a NaN among the next inputs to evaluate
    (TorchRL's GAE replaces it by the frame's own input).

    ``batch`` is ``[*B, T]``, time last, as :func:`collect` stacks it. Within an episode a
    frame's next inputs are the following frame's own, so only the next inputs that differ
    from the following frame's (each row's last step, the steps after which an env was reset)
    join the frames': about half the rows of TorchRL's GAE, which runs the critic on every
    frame and on every next one. The rows are padded to a multiple of ``_ROWS``: a matrix
    product's last rows past a full group take another kernel and round otherwise (on the CPU
    measured, the critic's output layer past a multiple of 4 rows). The values are then
    TorchRL's bit for bit wherever its own two passes are a multiple of ``_ROWS`` rows, as the
    recipes' batches are (``tests/test_training.py``); elsewhere a few rows may differ in the
    last bit. The critic must read one frame at a time (no recurrent module).
    """
    if "time" in batch.names[:-1]:
        return None
    root, following = batch.select(*in_keys), batch.get("next").select(*in_keys)
    T, dim = batch.shape[-1], batch.ndim - 1
    same = torch.ones((*batch.shape[:-1], T - 1), dtype=torch.bool, device=batch.device)
    for k in in_keys:
        equal = following.get(k).narrow(dim, 0, T - 1) == root.get(k).narrow(dim, 1, T - 1)
        same &= equal.flatten(batch.ndim).all(-1) if equal.ndim > batch.ndim else equal
    fresh = torch.cat([~same, same.new_ones((*batch.shape[:-1], 1))], -1)
    extra = following[fresh]
    if any(v.isnan().any() for v in extra.values(True, True) if v.is_floating_point()):
        return None
    rows = [root.reshape(batch.numel()), extra]
    pad = -(batch.numel() + len(extra)) % _ROWS
    if pad:
        rows.append(rows[0][:1].expand(pad))
    return _DistinctInputs(torch.cat(rows), fresh, same, len(extra))


def _write_state_values(
    critic: nn.Module, batch: TensorDictBase, key: str, inputs: _DistinctInputs
) -> None:
    """Writes the critic's value of each frame and of its next step into ``batch`` (``key`` and
    ``("next", key)``) from one pass over the batch's distinct ``inputs``."""
    n, T, dim = batch.numel(), batch.shape[-1], batch.ndim - 1
    values = critic(inputs.rows.clone(False)).get(key)
    value = values[:n].reshape(*batch.shape, *values.shape[1:])
    next_value = torch.empty_like(value)
    next_value[inputs.fresh] = values[n : n + inputs.evaluated]
    same = inputs.same
    next_value.narrow(dim, 0, T - 1)[same] = value.narrow(dim, 1, T - 1)[same]
    batch.set(key, value)
    batch.set(("next", key), next_value)
