"""The recipes' TensorBoard and W&B loggers (the ``[tensorboard]`` and ``[wandb]`` extras): a
tiny run logs every iteration's scalars, read back from the files each backend writes."""
from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

PRORL = Path(__file__).resolve().parents[1] / "recipes" / "prorl.py"


def _run(run_dir: Path, backend: str, tiny: list[str], **env: str) -> None:
    proc = subprocess.run(
        [sys.executable, str(PRORL), "task=cartpole", f"hydra.run.dir={run_dir}", *tiny, f"logger.backend={backend}"],
        capture_output=True, text=True, env={**os.environ, "PYTHONWARNINGS": "ignore", **env}, timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]


def _final_evaluation(run_dir: Path) -> dict:
    return json.loads((run_dir / "eval_history.json").read_text())[-1]


def _wandb_records(path: Path):
    """The records of a W&B run file: protobuf ``Record`` messages in LevelDB-log framing
    (a 7-byte header, then 32 KiB blocks of chunks, each with a 7-byte header of its own)."""
    from wandb.proto import wandb_internal_pb2

    data, block, pos, chunk = path.read_bytes(), 32768, 7, b""
    assert data[:4] == b":W&B", path
    while pos + 7 <= len(data):
        if block - pos % block < 7:  # a block's tail too short for a chunk header is padding
            pos += block - pos % block
            continue
        length, kind = int.from_bytes(data[pos + 4:pos + 6], "little"), data[pos + 6]
        chunk += data[pos + 7:pos + 7 + length]
        pos += 7 + length
        if kind in (1, 4):  # a full record, or the last chunk of one
            record = wandb_internal_pb2.Record()
            record.ParseFromString(chunk)
            chunk = b""
            yield record


@pytest.mark.skipif(
    importlib.util.find_spec("tensorboard") is None,
    reason='needs the [tensorboard] extra: pip install -e ".[tensorboard]"',
)
def test_tensorboard_logger_writes_every_iteration(tmp_path, tiny_prorl):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    _run(tmp_path, "tensorboard", tiny_prorl)
    (events,) = (tmp_path / "logs").iterdir()  # one experiment
    accumulator = EventAccumulator(str(events))
    accumulator.Reload()
    assert [e.step for e in accumulator.Scalars("loss_objective")] == [400, 800]
    (evaluation,) = accumulator.Scalars("eval/return_mean")
    final = _final_evaluation(tmp_path)
    assert evaluation.step == final["frames"]
    assert evaluation.value == pytest.approx(final["return_mean"])


@pytest.mark.skipif(
    importlib.util.find_spec("wandb") is None,
    reason='needs the [wandb] extra: pip install -e ".[wandb]"',
)
def test_wandb_logger_offline_writes_every_iteration(tmp_path, tiny_prorl):
    _run(tmp_path, "wandb", tiny_prorl, WANDB_MODE="offline", WANDB_SILENT="true")
    (run_file,) = (tmp_path / "logs" / "wandb").glob("offline-run-*/run-*.wandb")
    rows = [
        {item.key or "/".join(item.nested_key): json.loads(item.value_json) for item in record.history.item}
        for record in _wandb_records(run_file)
        if record.WhichOneof("record_type") == "history"
    ]
    assert [r["step"] for r in rows if "loss_objective" in r] == [400, 800]
    (evaluation,) = [r for r in rows if "eval/return_mean" in r]
    final = _final_evaluation(tmp_path)
    assert evaluation["eval/step"] == final["frames"]
    assert evaluation["eval/return_mean"] == pytest.approx(final["return_mean"])
