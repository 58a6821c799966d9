"""Atomic files: a crash mid-write never leaves a file that loads as if complete. Torch files
are checksummed, so a byte changed afterwards never loads silently, and load with
``weights_only=True``, so a hostile pickle never runs. Every file a run writes goes through
:func:`atomic_write_bytes` (JSON through :func:`write_json`)."""
from __future__ import annotations

import hashlib
import io
import json
import math
import os
import platform
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import torch

CHECKSUM_KEY = "sha256"


def _digest(obj: Any, digest: hashlib._Hash) -> None:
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


def atomic_write_bytes(data: bytes | memoryview, path: str | os.PathLike) -> Path:
    """Writes ``data`` to a temporary file beside ``path``, then renames it onto ``path``.

    A crash or a full disk never leaves a partial ``path``: it holds the previous content or
    the new. A failed write raises an ``OSError`` that names ``path``, not the temporary file,
    and leaves no temporary file behind.
    """
    path = Path(path)
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
        with os.fdopen(fd, "wb") as file:
            file.write(data)
        os.replace(tmp, path)
    except OSError as err:
        raise type(err)(err.errno, f"cannot write {str(path)!r}: {err.strerror}") from err
    finally:
        if tmp is not None and os.path.exists(tmp):
            os.remove(tmp)
    return path


def _finite_or_none(obj: Any) -> Any:
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _finite_or_none(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite_or_none(v) for v in obj]
    return obj


def write_json(obj: Any, path: str | os.PathLike, **dumps_kwargs: Any) -> Path:
    """Writes ``obj`` as JSON to ``path`` atomically (:func:`atomic_write_bytes`).

    A non-finite float is written as ``null``: JSON has no NaN or Infinity, and a reader that
    accepts Python's ``NaN`` would take it for a number.

    Examples:
        >>> import json, os, tempfile
        >>> path = write_json({"steps_per_s": float("nan"), "n": 3}, os.path.join(tempfile.mkdtemp(), "r.json"))
        >>> json.loads(path.read_text())
        {'steps_per_s': None, 'n': 3}
    """
    return atomic_write_bytes(json_text(obj, **dumps_kwargs).encode(), path)


def json_text(obj: Any, **dumps_kwargs: Any) -> str:
    """``json.dumps(obj)`` with every non-finite float as ``null`` (see :func:`write_json`).

    Examples:
        >>> json_text({"rate": float("inf")})
        '{"rate": null}'
    """
    return json.dumps(_finite_or_none(obj), allow_nan=False, **dumps_kwargs)



def json_line(obj: Any, path: str | os.PathLike | None = None) -> str:
    """:func:`json_text` of ``obj``, also written as one line to ``path`` atomically where one is
    given (what a benchmark prints and keeps).

    Examples:
        >>> import os, tempfile
        >>> path = os.path.join(tempfile.mkdtemp(), "r.json")
        >>> json_line({"rate": float("nan")}, path), open(path).read()
        ('{"rate": null}', '{"rate": null}\\n')
    """
    line = json_text(obj)
    if path is not None:
        atomic_write_bytes(f"{line}\n".encode(), path)
    return line



def machine_record(*modules: Any) -> dict[str, Any]:
    """What a measurement ran on: torch's threads, the CPUs, the processor, and the version of
    each of ``modules`` by name (a benchmark's record keeps it beside its figures).

    Examples:
        >>> import torch
        >>> record = machine_record(torch)
        >>> sorted(record), record["versions"] == {"torch": torch.__version__}
        (['cpu_count', 'machine', 'torch_threads', 'versions'], True)
    """
    return {
        "torch_threads": torch.get_num_threads(),
        "cpu_count": os.cpu_count(),
        "machine": platform.processor() or platform.machine(),
        "versions": {m.__name__: m.__version__ for m in modules},
    }


def read_json(path: str | os.PathLike, what: str) -> Any:
    """Reads the JSON file ``path``, with an error that names ``what`` and ``path``.

    Raises ``FileNotFoundError`` for a missing file and ``ValueError`` for one that is
    unreadable, truncated or not JSON.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no {what} at {str(path)!r}")
    try:
        return json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ValueError(f"{what} {str(path)!r} is truncated, corrupt or unreadable: {err}") from err


def atomic_torch_save(payload: dict[str, Any], path: str | os.PathLike) -> Path:
    """``torch.save`` to a temporary file beside ``path``, then an atomic rename onto it.

    The payload must be a dict; it gets its :func:`checksum` under ``"sha256"``, which
    :func:`checked_torch_load` verifies. The payload is serialised in memory first, so a failed
    write (a full disk, a directory without write permission) raises an ``OSError`` that names
    ``path``.
    """
    if not isinstance(payload, dict):
        raise TypeError(f"payload must be a dict, got {type(payload).__name__}")
    payload = {**payload, CHECKSUM_KEY: checksum(payload)}
    data = io.BytesIO()
    torch.save(payload, data)
    return atomic_write_bytes(data.getbuffer(), path)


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
