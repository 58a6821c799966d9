"""Sphinx configuration: API reference from ``__all__``, tutorials run by sphinx-gallery.

The built site is self-contained: MathJax is served from its ``_static`` folder, so the
equations render with no network (``tests/test_docs_browser.py`` checks it in Chromium).
"""
from __future__ import annotations

import os
import sys
from importlib.metadata import version as _installed_version
from pathlib import Path

# The tutorials and autodoc import torch: one thread, as everywhere on a shared machine.
os.environ.setdefault("OMP_NUM_THREADS", "1")

import torch  # noqa: E402

torch.set_num_threads(1)

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))

from offline_inventories import mapping  # noqa: E402

project = "torchrl_prorl"
author = "torchrl_prorl contributors"
copyright = "2026, torchrl_prorl contributors"
release = version = _installed_version("torchrl_prorl")

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.intersphinx",
    "sphinx.ext.mathjax",
    "sphinx-mathjax-offline",  # MathJax 3 copied into _static, no CDN
    "sphinx.ext.viewcode",
    "sphinx_gallery.gen_gallery",
    "apigen",
    "offline_inventories",
    "results_tables",  # the results page's tables, from compare.py's JSON files
]

templates_path = ["_templates"]
exclude_patterns = ["_build", "_intersphinx", "tutorials"]
root_doc = "index"

# -- API reference ---------------------------------------------------------------------------
# autosummary_generate: set by apigen to the pages it writes
autosummary_imported_members = False
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
autodoc_class_signature = "mixed"
# page titles and outlines name an object as a reader looks it up: "sample()", not
# "Uncertainty.sample()" (the title template is _templates/item.rst)
toc_object_entries_show_parents = "hide"
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_ivar = True  # "Attributes:" as fields: no second description of a documented member
napoleon_use_rtype = False

# -- links to torch, tensordict and torchrl ------------------------------------------------------
intersphinx_mapping = mapping("_intersphinx")
intersphinx_timeout = 10

# -- tutorials ---------------------------------------------------------------------------------
sphinx_gallery_conf = {
    "examples_dirs": ["tutorials"],
    "gallery_dirs": ["auto_tutorials"],
    "filename_pattern": r"\.py$",  # run every tutorial
    "within_subsection_order": "FileNameSortKey",
    "download_all_examples": False,
    "abort_on_example_error": True,
    "only_warn_on_example_error": False,
    "plot_gallery": "True",
    "reset_modules": (),
    "remove_config_comments": True,
    "show_memory": False,
    "write_computation_times": False,  # its pages load jQuery from a CDN, and readers need none
}

# -- output ------------------------------------------------------------------------------------
html_theme = "pydata_sphinx_theme"  # the theme PyTorch's and TorchRL's documentation build on
html_title = "torchrl_prorl"
html_static_path = ["_static"]
html_css_files = ["prorl.css"]
html_theme_options = {
    "navbar_align": "left",
    "show_toc_level": 2,
    # the results and performance pages: their wide tables get the width of the page outline
    "secondary_sidebar_items": {"**": ["page-toc"], "results": [], "performance": []},
}
# pages without children of their own: no empty section navigation, the text gets the width
html_sidebars = {page: [] for page in ("index", "concepts", "recipes", "results", "performance")}
