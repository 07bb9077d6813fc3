"""Sphinx configuration of the leafspring user guide.

Build from the repository root (after ``pip install -e ".[docs]"``)::

    sphinx-build -W -b html docs docs/_build/html

The gallery's examples (``docs/examples/plot_*.py``) run during the build; the spring-file keys, the CLI
reference and the benchmark tables are written from the code and from ``benchmarks/results`` at build time
(``docs/_ext/leafspring_docs.py``).
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
sys.path.insert(0, str(DOCS / "_ext"))
sys.path.insert(0, str(DOCS / "examples"))  # the examples' shared helper, _run.py

os.environ.setdefault("MPLBACKEND", "Agg")

import leafspring  # noqa: E402

project = "leafspring"
author = "the leafspring authors"
copyright = "2026, the leafspring authors"
version = release = leafspring.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx-mathjax-offline",  # MathJax served from the built site, so the equations render offline
    "sphinx.ext.intersphinx",
    "numpydoc",
    "sphinx_gallery.gen_gallery",
    "myst_parser",
    "leafspring_docs",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "examples/README.rst", "**.ipynb_checkpoints"]
templates_path = []

# --- API reference ---------------------------------------------------------------------------------------------
autosummary_generate = True
autodoc_default_options = {"members": True, "show-inheritance": False}
autodoc_member_order = "bysource"
autodoc_typehints = "none"  # numpydoc's Parameters sections carry the types and units
numpydoc_show_class_members = False  # autodoc's :members: lists them once
numpydoc_class_members_toctree = False
numpydoc_validation_checks = set()  # the docstrings' prose style is the project's; markup errors still fail
nitpicky = False

intersphinx_mapping = {}  # offline builds: no inventories fetched

# --- gallery ----------------------------------------------------------------------------------------------------
sphinx_gallery_conf = {
    "examples_dirs": "examples",
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "ignore_pattern": r"(^|/)_run\.py$",  # _run.py: the examples' helper, not an example
    "within_subsection_order": "FileNameSortKey",
    "download_all_examples": False,
    "remove_config_comments": True,
    "abort_on_example_error": True,
    "show_memory": False,
}

# --- MyST (campaign format, benchmark tables) ------------------------------------------------------------------
myst_enable_extensions = ["dollarmath"]
myst_heading_anchors = 0

# --- HTML -------------------------------------------------------------------------------------------------------
html_theme = "pydata_sphinx_theme"
html_title = "leafspring"
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "secondary_sidebar_items": ["page-toc"],
}
html_static_path = ["_static"]
html_css_files = ["leafspring.css"]
# pages without sub-pages: no (empty) section navigation, the width to the tables
html_sidebars = {page: [] for page in ("index", "physics", "spring_files", "campaign_format", "cli", "reference",
                                      "generated/results")}
html_show_sourcelink = False
