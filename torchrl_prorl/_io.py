"""Atomic, checksummed torch files: a crash mid-write never leaves a file that loads as if
complete, and a byte changed afterwards never loads silently."""
from __future__ import annotations

import hashlib
import io
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import torch

CHECKSUM_KEY = "sha256"


def _digest(obj: Any, digest: "hashlib._Hash") -> None:
    """Feeds every tensor's bytes, dtype and shape, and every other leaf's repr, in order."""
    if isinstance(obj, dict):
        for key, value in obj.items():
            digest.update(repr(key).encode())
            _digest(value, digest)
    elif isinstance(obj, (list, tuple)):
        digest.update(f"{type(obj).__name__}{len(obj)}".encode())
        for value in obj:
            _digest(value, digest)
    elif isinstance(obj, torch.Tensor):
        t = obj.detach().cpu().contiguous()
        digest.update(f"{t.dtype}{tuple(t.shape)}".encode())
        digest.update(t.reshape(-1).view(torch.uint8).numpy().data)
    elif isinstance(obj, np.ndarray):
        digest.update(f"{obj.dtype}{obj.shape}".encode())
        digest.update(np.ascontiguousarray(obj).view(np.uint8).data)
    else:
        digest.update(repr(obj).encode())


def checksum(payload: Any) -> str:
    """The SHA-256 of a payload's content (tensors' bytes, keys, other values)."""
    digest = hashlib.sha256()
    _digest(payload, digest)
    return digest.hexdigest()


def atomic_torch_save(payload: Any, path: str | os.PathLike) -> Path:
    """``torch.save`` to a temporary file beside ``path``, then an atomic rename onto it.

    The payload must be a dict; it gets its :func:`checksum` under ``"sha256"``, which :func:`checked_torch_load`
    verifies. The payload is serialised in memory first, so a failed write (a full disk, a
    directory without write permission) raises an ``OSError`` that names ``path``.
    """
    path = Path(path)
    if not isinstance(payload, dict):
        raise TypeError(f"payload must be a dict, got {type(payload).__name__}")
    payload = {**payload, CHECKSUM_KEY: checksum(payload)}
    data = io.BytesIO()
    torch.save(payload, data)
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
        with os.fdopen(fd, "wb") as file:
            file.write(data.getbuffer())
        os.replace(tmp, path)
    except OSError as err:
        raise type(err)(err.errno, f"cannot write {str(path)!r}: {err.strerror}") from err
    finally:
        if tmp is not None and os.path.exists(tmp):
            os.remove(tmp)
    return path


POLICY_FORMAT = "torchrl_prorl.policy/1"
CHECKPOINT_FORMAT = "torchrl_prorl.checkpoint/1"
#: The formats of the package's torch files (their ``"format"`` entry), named for messages.
FORMATS = {
    POLICY_FORMAT: "a policy file (save_policy)",
    CHECKPOINT_FORMAT: "a training checkpoint (save_checkpoint)",
}


def describe(payload: Any) -> str:
    """What a loaded torch file holds, for messages: ``"a policy file"``, ``"a training
    checkpoint"``, ``"a DynamicsModel file"``, or the payload's type."""
    if not isinstance(payload, dict):
        return f"a {type(payload).__name__}"
    if payload.get("format") in FORMATS:
        return FORMATS[payload["format"]]
    if isinstance(payload.get("class"), str):
        return f"a {payload['class']} file"
    return "a dict of no torchrl_prorl format"


def checked_torch_load(path: str | os.PathLike, what: str, *, map_location=None) -> dict[str, Any]:
    """Loads a file :func:`atomic_torch_save` wrote, with errors that name ``what`` and ``path``.

    The file is read with ``weights_only=True``: its pickle may build tensors, containers of
    plain values and tensordicts (which tensordict allow-lists itself), never run code. Raises
    ``FileNotFoundError`` for a missing file and ``ValueError`` for a truncated or foreign file,
    one that holds no checksum, or one whose content no longer matches its checksum.

    Examples:
        >>> import os, tempfile, torch
        >>> path = os.path.join(tempfile.mkdtemp(), "plain.pt")
        >>> torch.save({"weights": torch.ones(2)}, path)  # not written by atomic_torch_save
        >>> checked_torch_load(path, "policy file")
        Traceback (most recent call last):
        ...
        ValueError: policy file '...plain.pt' holds no checksum: ...
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no {what} at {str(path)!r}")
    try:
        payload = torch.load(path, map_location=map_location, weights_only=True)
    except Exception as err:  # truncated (EOFError, RuntimeError), foreign (UnpicklingError)
        raise ValueError(
            f"{what} {str(path)!r} is truncated, corrupt or unreadable: {err}"
        ) from err
    if not isinstance(payload, dict) or CHECKSUM_KEY not in payload:
        raise ValueError(
            f"{what} {str(path)!r} holds no checksum: it holds {describe(payload)} that "
            "torchrl_prorl did not write (or wrote before it kept checksums); write it again"
        )
    expected = payload.pop(CHECKSUM_KEY)
    if checksum(payload) != expected:
        raise ValueError(
            f"{what} {str(path)!r} is corrupt: its content no longer matches the checksum "
            "written with it"
        )
    return payload
