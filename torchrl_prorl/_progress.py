"""Progress bars that draw on a terminal or in a notebook and stay silent in a log file."""
from __future__ import annotations

from tqdm.auto import tqdm


def progress_bar(*args, progress: bool, **kwargs) -> tqdm:
    """A :class:`tqdm.auto.tqdm` bar, drawn only when ``progress`` and the output is a terminal.

    tqdm's ``disable=None`` turns a bar off when its stream is not a terminal (a file, a pipe,
    a captured run), where every refresh would otherwise become a line of the log; notebooks
    still get their widget.
    """
    return tqdm(*args, disable=None if progress else True, **kwargs)
