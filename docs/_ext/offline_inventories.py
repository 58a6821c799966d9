"""Intersphinx inventories of torch, tensordict and torchrl built from the installed packages.

``conf.py`` points intersphinx at each project's published ``objects.inv`` first and at these
files second, so an offline build (CI without network) still links the public classes and
functions of the three projects, at the URLs their documentation uses, instead of failing on an
unreachable inventory.
"""
from __future__ import annotations

import importlib
import inspect
import zlib
from pathlib import Path

#: Per project: its documentation root, the modules whose public names it documents, the page
#: pattern of a name, and names with a page of their own.
PROJECTS = {
    "torch": (
        "https://docs.pytorch.org/docs/stable/",
        ("torch", "torch.nn", "torch.optim", "torch.distributions"),
        "generated/{name}.html#{name}",
        {
            "torch.Tensor": "tensors.html#torch.Tensor",
            "torch.dtype": "tensor_attributes.html#torch.dtype",
            "torch.device": "tensor_attributes.html#torch.device",
            "torch.Size": "size.html#torch.Size",
        },
    ),
    "tensordict": (
        "https://docs.pytorch.org/tensordict/stable/",
        ("tensordict", "tensordict.nn"),
        "reference/generated/{name}.html#{name}",
        {},
    ),
    "torchrl": (
        "https://docs.pytorch.org/rl/stable/",
        (
            "torchrl.collectors",
            "torchrl.data",
            "torchrl.envs",
            "torchrl.envs.transforms",
            "torchrl.envs.utils",
            "torchrl.modules",
            "torchrl.objectives",
            "torchrl.objectives.value",
        ),
        "reference/generated/{name}.html#{name}",
        {},
    ),
}


def _objects(module_name: str):
    module = importlib.import_module(module_name)
    for name in sorted(dir(module)):
        if name.startswith("_"):
            continue
        obj = getattr(module, name, None)
        if inspect.isclass(obj):
            yield f"{module_name}.{name}", "py:class"
        elif inspect.isfunction(obj) or inspect.isbuiltin(obj):
            yield f"{module_name}.{name}", "py:function"


def write_inventory(path: Path, project: str) -> None:
    """Writes a Sphinx v2 ``objects.inv`` for ``project`` at ``path``."""
    _, modules, pattern, pages = PROJECTS[project]
    version = importlib.import_module(project).__version__
    lines = {}
    for module_name in modules:
        for full_name, role in _objects(module_name):
            uri = pages.get(full_name, pattern.format(name=full_name))
            lines[full_name] = f"{full_name} {role} 1 {uri} -"
    header = (
        "# Sphinx inventory version 2\n"
        f"# Project: {project}\n"
        f"# Version: {version}\n"
        "# The remainder of this file is compressed using zlib.\n"
    )
    body = zlib.compress("\n".join(lines.values()).encode() + b"\n")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(header.encode() + body)


def mapping(folder: str) -> dict:
    """The ``intersphinx_mapping``: each project's site, then its local inventory in ``folder``."""
    return {p: (url, (None, f"{folder}/{p}.inv")) for p, (url, *_) in PROJECTS.items()}


def _on_builder_inited(app) -> None:
    folder = Path(app.srcdir) / app.config.offline_inventories_dir
    for project in PROJECTS:
        write_inventory(folder / f"{project}.inv", project)


def setup(app):
    app.add_config_value("offline_inventories_dir", "_intersphinx", "env")
    # before intersphinx (priority 500) loads the inventories
    app.connect("builder-inited", _on_builder_inited, priority=300)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
