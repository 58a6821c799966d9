"""Progress bars draw on a terminal and write nothing to a file or a pipe."""
from __future__ import annotations

import io

from torchrl_prorl import DynamicsModel, LatinHypercubeSource, Pendulum
from torchrl_prorl._progress import progress_bar


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def _run(stream: io.StringIO, progress: bool) -> str:
    for _ in progress_bar(range(50), desc="stage", progress=progress, file=stream, mininterval=0):
        pass
    return stream.getvalue()


def test_bar_draws_on_a_terminal():
    assert "stage: 100%" in _run(_Terminal(), progress=True)


def test_bar_is_silent_off_a_terminal_or_when_not_asked():
    assert _run(io.StringIO(), progress=True) == ""
    assert _run(_Terminal(), progress=False) == ""


def test_fit_and_data_write_nothing_to_a_captured_stderr(capfd):
    task = Pendulum()
    buffer = LatinHypercubeSource(task, seed=0).make_buffer(200, progress=True)
    DynamicsModel(task).fit(buffer, epochs=3, batch_size=64, progress=True)
    assert capfd.readouterr().err == ""
