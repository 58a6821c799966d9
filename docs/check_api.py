"""Checks that a built HTML API reference documents every name of every public ``__all__``.

Usage: ``python docs/check_api.py <html-dir>`` after ``sphinx-build -b html docs <html-dir>``.
Exits 1 and lists what is missing: a module section, a name's link from the module that exports
it, or the page that documents the name.
"""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent / "_ext"))

from apigen import entries, group_of  # noqa: E402


def missing(html: Path) -> list[str]:
    """What the built reference under ``html`` lacks, one line each."""
    problems = []
    pages: dict[str, str] = {}
    for entry in entries():
        group = group_of(entry.module)
        page = html / "api" / f"{group}.html"
        if group not in pages:
            pages[group] = page.read_text(encoding="utf-8") if page.is_file() else ""
        text = pages[group]
        if f'id="module-{entry.module}"' not in text:
            problems.append(f"{page}: no section for module {entry.module}")
        if f'href="generated/{entry.canonical}.html#{entry.canonical}"' not in text:
            problems.append(f"{page}: {entry.module}.{entry.name} is not listed")
        target = html / "api" / "generated" / f"{entry.canonical}.html"
        if not target.is_file() or f'id="{entry.canonical}"' not in target.read_text(encoding="utf-8"):
            problems.append(f"{target}: no documentation of {entry.canonical}")
    return list(dict.fromkeys(problems))


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    html = Path(argv[0])
    problems = missing(html)
    for line in problems:
        print(line, file=sys.stderr)
    names = len(entries())
    print(f"API reference in {html}: {names} exported names checked, {len(problems)} problems")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
