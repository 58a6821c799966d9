"""The results tables, rendered from the JSON files ``recipes/compare.py`` writes.

``recipes/compare.py`` writes ``<study>.json`` next to its tables: a ``"rows"`` list, one entry
per row of a study with its ``"task"``, ``"row"``, ``"group"``, ``"seeds"`` and, for every column
key of ``compare.COLUMNS``, the ``{"mean", "std", "values"}`` over its seeds. The committed copies
live in ``docs/results/``; the directive

.. code-block:: rst

   .. results-table:: results/methods.json
      :task: pendulum
      :columns: transitions/training, static_{n}/success_rate
      :rows: PRO-RL (osi), PPO DR (osi)

renders one ``list-table`` per task (or the one ``:task:`` names) with the columns and rows
named (all of them by default, in the file's order), each cell as ``compare.py`` formats it, so
no figure on the results page is typed by hand. Under the tables it prints compare.py's note,
the file's ``"commands"`` (the commands that produced it) and its ``"source"``: a file whose
per-run metrics were not kept says so there.
"""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "recipes"))

from compare import COLUMNS, NOTE  # noqa: E402  (the columns' headers, keys and decimals)

HEADERS = {key: (header, decimals) for header, key, decimals in COLUMNS}


def label(entry: dict) -> str:
    """A row's name in its table: ``"<group>: <row>"`` for a sweep's row, as compare.py names it."""
    return f"{entry['group']}: {entry['row']}" if entry.get("group") else entry["row"]


def cell(summary: dict | None, decimals: int, seeds: int) -> str:
    """One cell, as compare.py writes it: the mean, ``± std`` when more than one seed counted.

    Args:
        summary: a row's ``{"mean", "std", "values"}`` for one column; ``values`` is None where
            the per-run metrics were not kept, and then every one of the row's seeds counted.
        decimals: the column's decimals.
        seeds: the row's seeds.
    """
    if summary is None or summary.get("mean") is None:
        return "\N{EM DASH}"
    values = summary.get("values")
    counted = sum(v is not None and not math.isnan(v) for v in values) if values is not None else seeds
    text = f"{summary['mean']:,.{decimals}f}"
    if counted > 1:
        text += f" ± {summary['std']:,.{decimals}f}"
    return text


def tables(study: dict, task: str | None = None, columns: list[str] | None = None,
           rows: list[str] | None = None) -> dict[str, list[list[str]]]:
    """Per task, the lines of cells of its table, header first.

    Args:
        study: a ``<study>.json`` as loaded.
        task: only this task's table.
        columns: the column keys to show, in order (all of ``compare.COLUMNS`` by default).
        rows: the row labels to show, in order (every row of the file by default).

    Raises:
        ValueError: naming a task, column or row the file does not have.
    """
    columns = list(HEADERS) if columns is None else columns
    if unknown := [c for c in columns if c not in HEADERS]:
        raise ValueError(f"columns {unknown} are not compare.py's; choose from {list(HEADERS)}")
    entries = study["rows"]
    known_tasks = list(dict.fromkeys(e["task"] for e in entries))
    if task is not None and task not in known_tasks:
        raise ValueError(f"task {task!r} is not in the file; it has {known_tasks}")
    out: dict[str, list[list[str]]] = {}
    for name in [task] if task is not None else known_tasks:
        by_label = {label(e): e for e in entries if e["task"] == name}
        wanted = list(by_label) if rows is None else rows
        if unknown := [r for r in wanted if r not in by_label]:
            raise ValueError(f"rows {unknown} are not in the {name} table; it has {list(by_label)}")
        lines = [["method", "seeds"] + [HEADERS[c][0] for c in columns]]
        for row in wanted:
            entry = by_label[row]
            lines.append([row, str(entry["seeds"])] + [
                cell(entry.get(c), HEADERS[c][1], entry["seeds"]) for c in columns])
        out[name] = lines
    return out


def list_table(title: str, lines: list[list[str]]) -> list[str]:
    """The reStructuredText ``list-table`` of one table, as compare.py's ``<study>.rst`` has it."""
    out = [f".. list-table:: {title}", "   :header-rows: 1", ""]
    for cells in lines:
        # a leading hyphen would start a bullet list
        cells = [c.replace("-", "\N{MINUS SIGN}") if c.startswith("-") else c for c in cells]
        out += [f"   * - {cells[0]}"] + [f"     - {c}" for c in cells[1:]]
    return out + [""]


def render(study: dict, task: str | None = None, columns: list[str] | None = None,
           rows: list[str] | None = None, title: str | None = None) -> list[str]:
    """The directive's reStructuredText: the tables (:func:`tables`' arguments; each captioned
    ``title`` or its task), compare.py's note, the file's commands and its source."""
    text: list[str] = []
    for name, lines in tables(study, task, columns, rows).items():
        text += list_table(title or name, lines)
    text += [NOTE, ""]
    if commands := study.get("commands"):
        text += ["*Produced by:* " + "; ".join(f"``{c}``" for c in commands), ""]
    if source := study.get("source"):
        text += [f"*Source:* {source}", ""]
    return text


def _names(argument: str) -> list[str]:
    return [part.strip() for part in argument.split(",") if part.strip()]


def setup(app) -> dict:
    # docutils only here: the functions above serve the tests, which run without Sphinx
    from docutils import nodes
    from docutils.parsers.rst import Directive, directives
    from docutils.statemachine import StringList

    class ResultsTable(Directive):
        """``.. results-table:: <json file, relative to the page>`` with ``:task:``,
        ``:columns:``, ``:rows:`` and ``:title:`` (the caption; the task's name by default)."""

        required_arguments = 1
        option_spec = {"task": directives.unchanged, "columns": _names, "rows": _names,
                       "title": directives.unchanged}

        def run(self) -> list[nodes.Node]:
            env = self.state.document.settings.env
            relative, path = env.relfn2path(self.arguments[0])
            env.note_dependency(relative)
            try:
                study = json.loads(Path(path).read_text(encoding="utf-8"))
                text = render(study, **self.options)
            except (OSError, ValueError, KeyError) as error:
                raise self.error(f"results-table {self.arguments[0]}: {error}") from error
            node = nodes.container(classes=["results-table"])
            self.state.nested_parse(StringList(text, source=path), self.content_offset, node)
            return [node]

    app.add_directive("results-table", ResultsTable)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
