"""The transition dataset: its format, saving and loading (its sources:
:mod:`~torchrl_prorl.data.source`).

A dataset is a TensorDict of N one-step transitions of a task's exact physics:

- ``"state"`` ``[N, state_dim]``, ``"action"`` ``[N, *action_shape]`` (one-hot int64 for a
  discrete task), ``"control"`` ``[N, 1]`` (the applied control, control noise included),
  ``"params"`` (one ``[N]`` entry per physics parameter of the task);
- ``("next", "state")`` ``[N, state_dim]``, ``("next", "reward")`` ``[N, 1]`` and
  ``("next", "terminated")`` ``[N, 1]`` bool.

On disk a dataset is a directory holding the memory-mapped TensorDict under ``data/`` and a
``metadata.json`` (format version, N, where it came from, the layout of every entry and a
checksum). The directory is written under a temporary name and renamed into place once
complete, so an interrupted save never leaves a directory that loads.
"""
from __future__ import annotations

import errno
import hashlib
import json
import logging
import os
import shutil
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import ReplayBuffer, TensorStorage

from torchrl_prorl import keys

_SPACE_MARGIN = 1 << 20  # bytes beyond the tensors: metadata, file-system blocks

__all__ = [
    "FORMAT_VERSION",
    "TRANSITION_KEYS",
    "DatasetError",
    "save_dataset",
    "read_metadata",
    "load_dataset",
    "load_buffer",
]

logger = logging.getLogger(__name__)

#: The version of the on-disk dataset format :func:`save_dataset` writes.
FORMAT_VERSION = 2  # 2: the checksum covers the metadata (N, source, seed, Φ, ...) too
#: The keys every transition holds, as sources produce them and datasets store them.
TRANSITION_KEYS = (
    keys.STATE,
    "action",
    keys.CONTROL,
    keys.PARAMS,
    ("next", keys.STATE),
    ("next", "reward"),
    ("next", "terminated"),
)
_FORMAT = "torchrl_prorl.transitions"
_METADATA = "metadata.json"
_DATA = "data"
# Written by this module: a caller's metadata may not set them.
_RESERVED = ("format", "format_version", "n", "entries", "sha256")


class DatasetError(RuntimeError):
    """A dataset directory that is incomplete, corrupt or of another format.

    Raised by :func:`read_metadata`, :func:`load_dataset` and :func:`load_buffer`; a missing
    directory raises :class:`FileNotFoundError` instead.

    Examples:
        >>> import tempfile
        >>> from torchrl_prorl.data import DatasetError, read_metadata
        >>> with tempfile.TemporaryDirectory() as tmp:  # a directory without a dataset
        ...     try:
        ...         read_metadata(tmp)
        ...     except DatasetError as err:
        ...         print("not a dataset")
        not a dataset
    """


# -- saving and loading ---------------------------------------------------------------------


def _key_name(key: str | tuple[str, ...]) -> str:
    return ".".join(key) if isinstance(key, tuple) else key


def _entries(td: TensorDictBase) -> dict[str, dict[str, Any]]:
    return {
        _key_name(k): {"shape": list(v.shape), "dtype": str(v.dtype).removeprefix("torch.")}
        for k, v in sorted(td.items(True, True), key=lambda kv: _key_name(kv[0]))
    }


def _checksum(td: TensorDictBase, record: dict[str, Any]) -> str:
    """The SHA-256 of the data and of every metadata entry but the checksum itself."""
    digest = hashlib.sha256()
    for k, v in sorted(td.items(True, True), key=lambda kv: _key_name(kv[0])):
        digest.update(_key_name(k).encode())
        digest.update(v.contiguous().view(-1).view(torch.uint8).numpy().data)
    digest.update(json.dumps({k: v for k, v in record.items() if k != "sha256"}, sort_keys=True).encode())
    return digest.hexdigest()


def _check_format(td: TensorDictBase) -> None:
    if not isinstance(td, TensorDictBase):
        raise TypeError(f"a dataset must be a TensorDict, got {type(td).__name__}")
    if td.batch_dims != 1:
        raise ValueError(f"a dataset must have batch size [N], got {list(td.batch_size)}")
    missing = [k for k in TRANSITION_KEYS if k not in td.keys(True)]
    if missing:
        raise ValueError(f"a dataset must hold the keys {list(TRANSITION_KEYS)}; missing {missing}")


def _write_metadata(directory: Path, record: dict[str, Any]) -> None:
    with open(directory / _METADATA, "w") as file:
        json.dump(record, file, indent=2)
        file.flush()
        os.fsync(file.fileno())


def _is_dataset(path: Path) -> bool:
    return (path / _METADATA).is_file()


def save_dataset(
    td: TensorDictBase,
    path: str | os.PathLike,
    *,
    metadata: Mapping[str, Any] | None = None,
    overwrite: bool = False,
) -> Path:
    """Saves a transition dataset to the directory ``path``, atomically.

    The data are memory-mapped into a temporary sibling directory, the metadata (format
    version, N, ``metadata``, the layout of each entry, a SHA-256 of the data) are written last,
    and the directory is then renamed to ``path``. An error or a killed process at any point
    leaves ``path`` as it was: nothing at ``path`` loads unless the save completed.

    Args:
        td: the transitions, a TensorDict of batch size ``[N]`` with the dataset keys.
        path: the directory to create.

    Keyword Args:
        metadata: JSON-serialisable facts to keep with the data (task, seed, ...).
        overwrite: replace a dataset already saved at ``path``. A directory that is not empty
            and holds no dataset is never replaced.

    Returns:
        the path of the dataset.

    Raises:
        FileExistsError: if ``path`` holds a dataset and ``overwrite`` is False, or holds
            something else.
        ValueError: if ``td`` lacks a dataset key or ``metadata`` sets a reserved key.

    Examples:
        >>> import tempfile
        >>> from torchrl_prorl.data import LatinHypercubeSource, read_metadata, save_dataset
        >>> from torchrl_prorl.tasks import Pendulum
        >>> td = LatinHypercubeSource(Pendulum(), seed=0).sample(50)
        >>> with tempfile.TemporaryDirectory() as tmp:
        ...     path = save_dataset(td, f"{tmp}/lhs", metadata={"note": "tiny"})
        ...     record = read_metadata(path)
        >>> record["n"], record["note"]
        (50, 'tiny')
    """
    _check_format(td)
    metadata = dict(metadata or {})
    clash = [k for k in _RESERVED if k in metadata]
    if clash:
        raise ValueError(f"metadata may not set the reserved keys {clash}")
    path = Path(path)
    target = path.resolve()
    if target.exists():
        if not target.is_dir():
            raise FileExistsError(f"{path} exists and is not a directory")
        if _is_dataset(target):
            if not overwrite:
                raise FileExistsError(f"{path} already holds a dataset; pass overwrite=True")
        elif any(target.iterdir()):
            raise FileExistsError(
                f"{path} is not empty and holds no dataset; refusing to replace it"
            )
    record = {
        "format": _FORMAT,
        "format_version": FORMAT_VERSION,
        "n": int(td.shape[0]),
        **metadata,
        "entries": _entries(td),
    }
    record["sha256"] = _checksum(td, record)
    json.dumps(record)  # fail on unserialisable metadata before writing anything
    target.parent.mkdir(parents=True, exist_ok=True)
    # memory-mapped writes to a full disk die of SIGBUS, not an exception: check the room first
    needed = td.bytes() + _SPACE_MARGIN
    free = shutil.disk_usage(target.parent).free
    if free < needed:
        raise OSError(
            errno.ENOSPC,
            f"no space left on device for the dataset {str(path)!r}: it needs {needed:,} bytes, "
            f"{free:,} are free",
        )
    # A sibling is on the same file system, so a rename moves it into place at once.
    work = Path(tempfile.mkdtemp(prefix=f".{target.name}.tmp-", dir=target.parent))
    new, old = work / "new", work / "old"
    try:
        new.mkdir()
        try:
            td.memmap(new / _DATA, copy_existing=True)
            _write_metadata(new, record)
        except (OSError, RuntimeError) as err:  # named by the target, not the temporary file
            raise OSError(f"could not write the dataset {str(path)!r}: {err}") from err
        if target.exists():
            os.rename(target, old)
            try:
                os.rename(new, target)
            except BaseException:
                os.rename(old, target)
                raise
        else:
            os.rename(new, target)
    finally:
        # Keep the old dataset if it could not be moved back.
        if target.exists() or not old.exists():
            shutil.rmtree(work, ignore_errors=True)
    logger.info("saved %d transitions to %s", record["n"], path)
    return path


def read_metadata(path: str | os.PathLike) -> dict[str, Any]:
    """The metadata of the dataset saved at ``path``, checked for format and version.

    The record holds the format and its version, N, the layout of each entry, the data's
    SHA-256, and the keys the saver passed as ``metadata`` (a source's :meth:`metadata
    <TransitionSource.metadata>`: task, seed, Φ, ...).

    Args:
        path: the dataset directory written by :func:`save_dataset`.

    Raises:
        FileNotFoundError: if ``path`` does not exist.
        DatasetError: if ``path`` holds no complete dataset of this format and version.

    Examples:
        >>> import tempfile
        >>> from torchrl_prorl.data import FORMAT_VERSION, LatinHypercubeSource, read_metadata
        >>> from torchrl_prorl.tasks import CartPole
        >>> with tempfile.TemporaryDirectory() as tmp:
        ...     _ = LatinHypercubeSource(CartPole(), seed=3).make_buffer(20, f"{tmp}/lhs")
        ...     record = read_metadata(f"{tmp}/lhs")
        >>> record["format_version"] == FORMAT_VERSION, record["n"], record["seed"]
        (True, 20, 3)
    """
    path = Path(path)
    if not path.is_dir():
        raise FileNotFoundError(f"no dataset directory at {path}")
    if not _is_dataset(path):
        raise DatasetError(
            f"{path} holds no {_METADATA}: it is not a dataset, or its save did not complete"
        )
    try:
        with open(path / _METADATA) as file:
            record = json.load(file)
    except (OSError, ValueError) as err:
        raise DatasetError(f"{path / _METADATA} is unreadable or corrupt: {err}") from err
    if not isinstance(record, dict) or record.get("format") != _FORMAT:
        raise DatasetError(f"{path} is not a {_FORMAT} dataset")
    if record.get("format_version") != FORMAT_VERSION:
        raise DatasetError(
            f"{path} has format version {record.get('format_version')!r}; this code reads "
            f"version {FORMAT_VERSION}"
        )
    return record


def load_dataset(
    path: str | os.PathLike,
    *,
    verify: bool = True,
    task: str | None = None,
    expect: dict[str, Any] | None = None,
) -> TensorDict:
    """Loads the dataset saved at ``path`` as a memory-mapped TensorDict.

    The files are mapped copy-on-write: writing into the result never changes the dataset.

    Args:
        path: the dataset directory written by :func:`save_dataset`.

    Keyword Args:
        verify: recompute the checksum of the data (reads every byte once).
        task: the name of the task the data must have been recorded for; ``None`` accepts any.
        expect: metadata entries the dataset must hold with these values (e.g. the ``n``,
            ``source``, ``seed`` and ``uncertainty`` a resumed run was configured with).

    Raises:
        FileNotFoundError: if ``path`` does not exist.
        DatasetError: if the dataset is incomplete, corrupt, of another format or of another
            task than ``task``.

    Examples:
        >>> import tempfile
        >>> from torchrl_prorl.data import LatinHypercubeSource, load_dataset, save_dataset
        >>> from torchrl_prorl.tasks import CartPole
        >>> source = LatinHypercubeSource(CartPole(), seed=0)
        >>> td = source.sample(100)
        >>> with tempfile.TemporaryDirectory() as tmp:
        ...     _ = save_dataset(td, f"{tmp}/cartpole_lhs", metadata=source.metadata())
        ...     (load_dataset(f"{tmp}/cartpole_lhs") == td).all()
        True
    """
    record = read_metadata(path)
    path = Path(path)
    if task is not None and record.get("task") != task:
        raise DatasetError(
            f"{path} holds transitions of task {record.get('task')!r}, not of {task!r}"
        )
    try:
        td = TensorDict.load_memmap(path / _DATA, mode="r")
    except Exception as err:
        raise DatasetError(f"the data of {path} cannot be loaded: {err}") from err
    if td.batch_size != (record["n"],) or _entries(td) != record["entries"]:
        raise DatasetError(
            f"the data of {path} do not match its metadata: expected N={record['n']} and entries "
            f"{record['entries']}, found batch size {list(td.batch_size)} and {_entries(td)}"
        )
    if verify and _checksum(td, record) != record["sha256"]:
        raise DatasetError(
            f"the data of {path} are corrupt: the checksum of their data and metadata does not match"
        )
    for key, value in (expect or {}).items():
        if record.get(key) != value:
            raise DatasetError(
                f"{path} holds a dataset with {key}={record.get(key)!r}, expected {key}={value!r}"
            )
    return td


def load_buffer(
    path: str | os.PathLike,
    *,
    verify: bool = True,
    task: str | None = None,
    expect: dict[str, Any] | None = None,
    **buffer_kwargs,
) -> ReplayBuffer:
    """A replay buffer over the memory-mapped dataset saved at ``path``.

    Args:
        path: the dataset directory written by :func:`save_dataset`.

    Keyword Args:
        verify: check the data's checksum (see :func:`load_dataset`).
        task: the task the data must be of (see :func:`load_dataset`).
        expect: metadata the dataset must hold (see :func:`load_dataset`).
        **buffer_kwargs: passed to :class:`~torchrl.data.ReplayBuffer`.

    Examples:
        >>> import tempfile
        >>> from torchrl_prorl.data import LatinHypercubeSource, load_buffer
        >>> from torchrl_prorl.tasks import CartPole
        >>> with tempfile.TemporaryDirectory() as tmp:
        ...     _ = LatinHypercubeSource(CartPole(), seed=0).make_buffer(40, f"{tmp}/lhs")
        ...     buffer = load_buffer(f"{tmp}/lhs", batch_size=8)
        ...     len(buffer), buffer.sample()["action"].shape
        (40, torch.Size([8, 2]))
    """
    td = load_dataset(path, verify=verify, task=task, expect=expect)
    return ReplayBuffer(storage=TensorStorage(td), **buffer_kwargs)

