"""A recipe run's directory: checked, locked and (with ``overwrite=true``) cleared before Hydra
writes anything into it.

Hydra writes ``.hydra/*.yaml`` and opens ``<job>.log`` in the run directory before the recipe's
code runs; a command refused then (by the lock, a failed resume check, or "already holds a
run") would already have changed the run it was refused from. :class:`RunDirGuard`, a Hydra
callback every recipe's config names (``recipes/conf/shared/run_dir.yaml``), does the checks in
``on_run_start``, before Hydra's job starts; :func:`take_run_dir` is the one place they live,
and :func:`~prorl_recipes.run.start_run` calls it too (a no-op for the directory the callback
took; the check itself for a multirun's jobs, which Hydra starts without a callback before
their directory is written, and for callers outside Hydra).
"""
from __future__ import annotations

import copy
import fcntl
import os
import shutil
from pathlib import Path
from typing import IO, Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, ListConfig, OmegaConf, open_dict, read_write

from .config import check_settings

RUN_MARKERS = ("checkpoint.pt", "metrics.json", "policy.pt")
# what overwrite=true removes: the markers, everything resume=true would read back, and the
# rest of a run's outputs (plots, logs), whatever its task
RUN_OUTPUTS = (
    *RUN_MARKERS, "eval_history.json", "surrogate.pt", "surrogate.json", "data", "config.yaml", "logs",
)
RUN_OUTPUT_PATTERNS = ("*.png",)
HYDRA_OUTPUTS = (".hydra", "*.log")  # Hydra's own: cleared only before Hydra writes its new ones
# settings a resumed run may change: they do not alter the result
RESUMABLE = {"resume", "overwrite", "checkpoint.stop_after", "logger.backend"}
# The directory this process holds (its lock, held until the process exits or takes its next
# directory, as the jobs of a multirun do under Hydra's basic launcher).
_HELD: dict[str, Any] = {}


def _flat(cfg: DictConfig, prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in cfg.items():
        if key == "hydra":
            continue
        if isinstance(value, DictConfig):
            out.update(_flat(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = OmegaConf.to_container(value) if isinstance(value, ListConfig) else value
    return out


def lock_run_dir(run_dir: Path) -> IO:
    """Takes the exclusive lock of ``run_dir`` (``.lock``), held until the file is closed or
    the process ends (a killed process releases it); raises if another run holds it."""
    run_dir.mkdir(parents=True, exist_ok=True)
    lock = open(run_dir / ".lock", "a")
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError as err:
        lock.close()
        raise RuntimeError(
            f"another run is using {str(run_dir)!r} (it holds {str(run_dir / '.lock')!r}); wait "
            "for it to end or choose another hydra.run.dir"
        ) from err
    return lock


def load_config(run_dir: Path) -> DictConfig:
    """The config a run in ``run_dir`` saved, with an error naming the file if it is
    missing, unreadable or not a mapping."""
    path = run_dir / "config.yaml"
    try:
        cfg = OmegaConf.load(path)
    except Exception as err:  # OSError, yaml's errors, OmegaConf's
        raise ValueError(f"the run's config {str(path)!r} is missing, truncated or unreadable: {err}") from err
    if not isinstance(cfg, DictConfig):
        raise ValueError(f"the run's config {str(path)!r} holds no mapping of settings")
    return cfg


def check_run_dir(run_dir: Path, cfg: DictConfig) -> None:
    """Raises unless ``cfg`` may use ``run_dir``: a directory holding another run needs
    ``resume=true`` (with the run's own settings, :data:`RESUMABLE` aside) or ``overwrite=true``.
    Changes nothing."""
    if OmegaConf.select(cfg, "resume", default=False):
        if not (run_dir / "checkpoint.pt").is_file():
            raise FileNotFoundError(
                f"resume=true but {str(run_dir)!r} holds no checkpoint.pt; nothing to resume"
            )
        saved, now = _flat(load_config(run_dir)), _flat(cfg)
        changed = sorted(k for k in saved.keys() | now.keys() if saved.get(k) != now.get(k) and k not in RESUMABLE)
        if changed:
            raise ValueError(f"resume=true with settings that differ from the run's config.yaml: {changed}")
        return
    existing = [m for m in RUN_MARKERS if (run_dir / m).exists()]
    if existing and not cfg.overwrite:
        raise FileExistsError(
            f"{str(run_dir)!r} already holds a run ({', '.join(existing)}); pass resume=true to "
            "continue it, overwrite=true to replace it, or choose another hydra.run.dir"
        )


def clear_run_dir(run_dir: Path, *, hydra_outputs: bool) -> None:
    """Removes a previous run's outputs from ``run_dir`` (those of :data:`RUN_OUTPUTS` and
    :data:`RUN_OUTPUT_PATTERNS`, and with ``hydra_outputs`` Hydra's ``.hydra`` and logs)."""
    patterns = (*RUN_OUTPUTS, *RUN_OUTPUT_PATTERNS, *(HYDRA_OUTPUTS if hydra_outputs else ()))
    for pattern in patterns:
        for path in run_dir.glob(pattern):
            if not path.is_dir() or path.is_symlink():
                path.unlink()
            elif path.name != "data" or (path / "metadata.json").is_file():  # data: a dataset only
                shutil.rmtree(path)


def take_run_dir(run_dir: Path, cfg: DictConfig, *, before_hydra: bool = False) -> None:
    """Locks ``run_dir`` (:func:`lock_run_dir`), checks it for ``cfg`` (:func:`check_run_dir`)
    and, with ``overwrite=true``, clears the run it held (:func:`clear_run_dir`; Hydra's own
    files too when ``before_hydra``, i.e. before Hydra writes the new ones). Nothing changes
    in a directory whose check fails. A directory this process took already is left as it is."""
    key = str(run_dir.resolve())
    if _HELD.get("dir") == key:
        return
    if run_dir.exists() and not os.access(run_dir, os.W_OK):
        raise PermissionError(f"the run directory {str(run_dir)!r} is not writable")
    if "lock" in _HELD:  # the previous job of a multirun
        _HELD.pop("lock").close()
        _HELD.pop("dir")
    lock = lock_run_dir(run_dir)
    try:
        check_run_dir(run_dir, cfg)
    except BaseException:
        lock.close()
        raise
    _HELD.update(lock=lock, dir=key)
    # overwrite=true: whatever an earlier run left, finished or killed before its first marker
    if cfg.overwrite and not OmegaConf.select(cfg, "resume", default=False):
        clear_run_dir(run_dir, hydra_outputs=before_hydra)


class RunDirGuard(Callback):
    """Hydra callback: checks the settings and takes the run directory (:func:`take_run_dir`)
    before Hydra writes ``.hydra/`` and its log there, so that a refused command leaves the
    directory as it was.

    Named in a recipe's config as::

        hydra:
          callbacks:
            run_dir:
              _target_: prorl_recipes.rundir.RunDirGuard

    A refused command exits with the error's message (Hydra turns an exception raised in a
    callback into a warning and starts the job). Only a single run (not a multirun, whose job
    directories Hydra names as it starts each job) is taken here;
    :func:`~prorl_recipes.run.start_run` takes a multirun job's.
    """

    def on_run_start(self, config: DictConfig, config_name: str | None = None, **kwargs: Any) -> None:
        task_cfg = copy.deepcopy(config)  # the config the job gets: Hydra's own node removed
        with read_write(task_cfg), open_dict(task_cfg):
            del task_cfg["hydra"]
        try:
            check_settings(task_cfg)
            take_run_dir(Path(config.hydra.run.dir), task_cfg, before_hydra=True)
        except Exception as err:  # Hydra would turn it into a warning and start the job
            raise SystemExit(f"{type(err).__name__}: {err}") from err
