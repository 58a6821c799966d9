"""Writes the API reference from the package's ``__all__`` lists, so new public names need no edit.

Every public module (no component starting with ``_``) that defines ``__all__`` gets a section;
the modules are grouped into one page per top-level subpackage or module of ``torchrl_prorl``.
Each exported object is documented once, on the page of its *canonical* module: the module it
was defined in when that module exports it, else the deepest module that exports it. Every other
module that exports it lists it in a table linking to that page.
"""
from __future__ import annotations

import importlib
import pkgutil
from dataclasses import dataclass
from pathlib import Path

PACKAGE = "torchrl_prorl"


@dataclass(frozen=True)
class Entry:
    """One name of one module's ``__all__``, with where its page lives."""

    module: str
    name: str
    canonical: str  # the full dotted name of the page that documents it

    @property
    def documented_here(self) -> bool:
        return self.canonical == f"{self.module}.{self.name}"


def public_modules(package: str = PACKAGE) -> list[str]:
    """The importable public modules of ``package`` that define ``__all__``, package first."""
    root = importlib.import_module(package)
    names = [package] + [
        info.name
        for info in pkgutil.walk_packages(root.__path__, f"{package}.")
        if not any(part.startswith("_") for part in info.name.split("."))
    ]
    return sorted(
        (n for n in names if hasattr(importlib.import_module(n), "__all__")),
        key=lambda n: (n.split("."), n),
    )


def entries(package: str = PACKAGE) -> list[Entry]:
    """Every ``(module, name)`` of every public ``__all__``, with its canonical page."""
    exported: dict[tuple[str, int], list[str]] = {}
    pairs = []
    for module_name in public_modules(package):
        module = importlib.import_module(module_name)
        for name in module.__all__:
            obj = getattr(module, name)
            exported.setdefault((name, id(obj)), []).append(module_name)
            pairs.append((module_name, name, obj))
    out = []
    for module_name, name, obj in pairs:
        owners = exported[(name, id(obj))]
        home = getattr(obj, "__module__", None)
        canonical = home if home in owners else max(owners, key=lambda m: (m.count("."), m))
        out.append(Entry(module_name, name, f"{canonical}.{name}"))
    return out


def group_of(module: str) -> str:
    """The page a module's section lives on: the package itself or its top-level child."""
    return ".".join(module.split(".")[:2])


def _underline(title: str, char: str) -> str:
    return f"{title}\n{char * len(title)}\n"


def _autosummary(names: list[str], toctree: bool) -> str:
    lines = [".. autosummary::", "   :nosignatures:"]
    if toctree:
        lines += ["   :toctree: generated", "   :template: item.rst"]
    return "\n".join(lines + [""] + [f"   {n}" for n in names]) + "\n"


def relative_name(name: str, module: str) -> str:
    """``name`` relative to ``module`` where it lies inside it (autosummary's convention)."""
    return name[len(module) + 1 :] if name.startswith(f"{module}.") else name


def _section(module: str, items: list[Entry], heading: str | None) -> str:
    parts = [_underline(heading, "-")] if heading else []
    parts += [f".. automodule:: {module}\n", f".. currentmodule:: {module}\n"]
    here = [relative_name(e.canonical, module) for e in items if e.documented_here]
    elsewhere = [f"~{relative_name(e.canonical, module)}" for e in items if not e.documented_here]
    if here:
        parts.append(_autosummary(here, toctree=True))
    if elsewhere:
        parts.append(f"Also exported by ``{module}``:\n")
        parts.append(_autosummary(elsewhere, toctree=False))
    return "\n".join(parts)


def write_api(outdir: Path, package: str = PACKAGE) -> list[str]:
    """Writes ``outdir/index.rst`` and one page per group; returns the pages' module groups.

    Files whose text is unchanged are left alone, so incremental builds stay incremental; pages
    and autosummary stubs of names that are no longer exported are removed.
    """
    outdir.mkdir(parents=True, exist_ok=True)
    all_entries = entries(package)
    modules = list(dict.fromkeys(e.module for e in all_entries))
    groups = list(dict.fromkeys(group_of(m) for m in modules))
    pages = {}
    for group in groups:
        sections = [_underline(f"``{group}``", "=")]
        for module in (m for m in modules if group_of(m) == group):
            items = [e for e in all_entries if e.module == module]
            sections.append(_section(module, items, None if module == group else f"``{module}``"))
        pages[f"{group}.rst"] = "\n".join(sections)
    toctree = "\n".join(f"   {g}" for g in groups)
    pages["index.rst"] = (
        _underline("API reference", "=")
        + "\nEvery name in the ``__all__`` of ``torchrl_prorl`` and of its public modules, "
        "generated from those lists. Each object has one page, under the module that defines "
        "it; the packages that re-export it link there.\n\n"
        + f".. toctree::\n   :maxdepth: 2\n\n{toctree}\n"
    )
    for filename, text in pages.items():
        path = outdir / filename
        if not path.is_file() or path.read_text() != text:
            path.write_text(text)
    # pages of names no longer exported would be orphans, which a -W build rejects
    for stale in outdir.glob("*.rst"):
        if stale.name not in pages:
            stale.unlink()
    documented = {e.canonical for e in all_entries if e.documented_here}
    for stale in (outdir / "generated").glob("*.rst"):
        if stale.stem not in documented:
            stale.unlink()
    return groups


def _on_config_inited(app, config) -> None:
    groups = write_api(Path(app.srcdir) / "api")
    # name the pages: an incremental build lists new source files only after autosummary ran
    config.autosummary_generate = [f"api/{group}.rst" for group in groups]


def setup(app):
    # before the environment lists the source files, so autosummary finds the pages
    app.connect("config-inited", _on_config_inited)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
