"""Integrity of the package's torch files: policy.pt, surrogate.pt and checkpoints (issue 13)."""
from __future__ import annotations

import errno
import os
import tempfile

import pytest
import torch

from torchrl_prorl import DynamicsModel, load_policy
from torchrl_prorl._io import atomic_torch_save, checked_torch_load
from torchrl_prorl.policy import make_actor_critic, save_policy
from torchrl_prorl.tasks import CartPole, Pendulum
from torchrl_prorl.training import load_checkpoint, save_checkpoint


def _save_policy(path):
    torch.manual_seed(0)
    actor, _ = make_actor_critic(CartPole(), hidden=(8,))
    save_policy(path, actor, CartPole(), hidden=(8,))
    return next(iter(actor.state_dict().values()))


def _save_surrogate(path):
    model = DynamicsModel(Pendulum(), hidden=(8,))
    with torch.no_grad():
        model.net[0].weight.normal_()
    model.save(path)
    return model.net[0].weight


def _save_checkpoint(path):
    weights = torch.linspace(0.5, 1.5, 64)
    save_checkpoint(path, {"iteration": 3, "weights": weights})
    return weights


KINDS = {
    "policy": (_save_policy, load_policy),
    "surrogate": (_save_surrogate, lambda p: DynamicsModel.load(p)),
    "checkpoint": (_save_checkpoint, load_checkpoint),
}


def _flip_a_byte_of(path, tensor: torch.Tensor) -> None:
    data = bytearray(path.read_bytes())
    at = data.find(tensor.detach().contiguous().numpy().tobytes()[:16])
    assert at >= 0, "the tensor's bytes are not stored verbatim"
    data[at + 5] ^= 0x10
    path.write_bytes(bytes(data))


@pytest.mark.parametrize("kind", KINDS)
def test_a_flipped_byte_inside_a_tensor_fails_the_checksum(tmp_path, kind):
    save, load = KINDS[kind]
    path = tmp_path / f"{kind}.pt"
    tensor = save(path)
    load(path)
    _flip_a_byte_of(path, tensor)  # today this loads, with one weight changed
    with pytest.raises(ValueError, match=rf"{path.name}' is corrupt: its content no longer matches"):
        load(path)


@pytest.mark.parametrize("kind", KINDS)
def test_a_truncated_file_names_its_path(tmp_path, kind):
    save, load = KINDS[kind]
    path = tmp_path / f"{kind}.pt"
    save(path)
    path.write_bytes(path.read_bytes()[:200])  # today: a bare error with no path
    with pytest.raises(ValueError, match=rf"{path.name}' is truncated, corrupt or unreadable"):
        load(path)


def test_a_file_written_without_a_checksum_still_loads(tmp_path):
    path = tmp_path / "old.pt"
    torch.save({"iteration": 1}, path)
    assert checked_torch_load(path, "checkpoint") == {"iteration": 1}


def test_an_unwritable_directory_names_the_target_not_the_temporary_file(tmp_path, monkeypatch):
    def denied(dir, prefix, suffix):  # what mkstemp raises in a directory without write access
        raise PermissionError(errno.EACCES, "Permission denied", f"{dir}/{prefix}k3j2{suffix}")

    monkeypatch.setattr(tempfile, "mkstemp", denied)
    with pytest.raises(PermissionError, match=rf"cannot write '{tmp_path}/policy.pt': Permission denied"):
        _save_policy(tmp_path / "policy.pt")


def test_a_full_disk_says_so_and_leaves_no_file(tmp_path, monkeypatch):
    # /dev/full answers every write with ENOSPC, as a full disk does
    def full(**kwargs):
        return os.open("/dev/full", os.O_WRONLY), str(tmp_path / "x.tmp")

    monkeypatch.setattr(tempfile, "mkstemp", full)
    with pytest.raises(OSError, match=rf"cannot write '{tmp_path}/c.pt': No space left on device") as info:
        atomic_torch_save({"a": torch.ones(3)}, tmp_path / "c.pt")
    assert info.value.errno == errno.ENOSPC
    assert not (tmp_path / "c.pt").exists()
