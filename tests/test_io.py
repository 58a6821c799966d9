"""Integrity of the package's torch files: policy.pt, surrogate.pt and checkpoints (issue 13)."""
from __future__ import annotations

import errno
import os
import tempfile

import pytest
import torch

from torchrl_prorl import DynamicsModel, load_policy
from torchrl_prorl._io import atomic_torch_save, write_json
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


@pytest.fixture(params=list(KINDS))
def saved(request, tmp_path):
    """A file of each kind, saved: its path, its loader and the tensor it holds."""
    save, load = KINDS[request.param]
    path = tmp_path / f"{request.param}.pt"
    return path, load, save(path)


def test_a_flipped_byte_inside_a_tensor_fails_the_checksum(saved):
    path, load, tensor = saved
    load(path)
    _flip_a_byte_of(path, tensor)  # today this loads, with one weight changed
    with pytest.raises(ValueError, match=rf"{path.name}' is corrupt: its content no longer matches"):
        load(path)


def test_a_truncated_file_names_its_path(saved):
    path, load, _ = saved
    path.write_bytes(path.read_bytes()[:200])  # today: a bare error with no path
    with pytest.raises(ValueError, match=rf"{path.name}' is truncated, corrupt or unreadable"):
        load(path)


def test_a_file_without_its_checksum_does_not_load(saved):
    path, load, _ = saved
    payload = torch.load(path, weights_only=True)
    del payload["sha256"]
    torch.save(payload, path)  # today: loads unverified, as a file from before checksums
    with pytest.raises(ValueError, match=rf"{path.name}' holds no checksum"):
        load(path)


@pytest.mark.parametrize("kind", KINDS)
def test_a_pickle_that_runs_code_does_not_run(tmp_path, kind, hostile_pickle):
    """F11: today load_checkpoint unpickles with weights_only=False and writes the marker."""
    _, load = KINDS[kind]
    path = tmp_path / f"{kind}.pt"
    obj, marker = hostile_pickle
    torch.save({"iteration": 1, "x": obj}, path)
    with pytest.raises(ValueError, match=rf"{path.name}' is truncated, corrupt or unreadable"):
        load(path)
    assert not marker.exists()


def test_a_checkpoint_given_as_a_policy_is_named_a_checkpoint(tmp_path):
    _save_checkpoint(tmp_path / "checkpoint.pt")
    with pytest.raises(ValueError, match="not a torchrl_prorl policy file .*: it holds a training checkpoint"):
        load_policy(tmp_path / "checkpoint.pt")
    _save_policy(tmp_path / "policy.pt")
    with pytest.raises(ValueError, match="is not a checkpoint .*: it holds a policy file"):
        load_checkpoint(tmp_path / "policy.pt")


def test_a_checkpoint_of_another_run_names_the_setting(tmp_path):
    path = save_checkpoint(tmp_path / "c.pt", {"task": "cartpole", "network": {"policy": "mlp"}})
    assert load_checkpoint(path, expect={"task": "cartpole"})["network"] == {"policy": "mlp"}
    with pytest.raises(ValueError, match=r"network=\{'policy': 'mlp'\}, this run has network=\{'policy': 'gru'\}"):
        load_checkpoint(path, expect={"task": "cartpole", "network": {"policy": "gru"}})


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


def test_json_on_a_full_disk_names_the_path_and_leaves_the_previous_file(tmp_path, monkeypatch):
    """Today metrics.json is written in place: a full disk leaves a 0-byte file that marks the
    directory as a finished run, and the error names no path."""
    path = write_json({"before": 1}, tmp_path / "metrics.json")

    def full(**kwargs):
        return os.open("/dev/full", os.O_WRONLY), str(tmp_path / "x.tmp")

    monkeypatch.setattr(tempfile, "mkstemp", full)
    with pytest.raises(OSError, match=rf"cannot write '{path}': No space left on device"):
        write_json({"after": 2}, path)
    assert path.read_text() == '{"before": 1}'


def test_json_writes_null_for_nan_and_infinity(tmp_path):
    path = write_json({"a": float("nan"), "b": [float("inf"), 1.5]}, tmp_path / "r.json")
    assert path.read_text() == '{"a": null, "b": [null, 1.5]}'
