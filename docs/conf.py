"""Sphinx configuration of armtune's documentation (MyST Markdown pages, API reference by autodoc)."""

from __future__ import annotations

import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
if (SRC / "armtune").is_dir():
    sys.path.insert(0, str(SRC))

import armtune  # noqa: E402

project = "armtune"
author = "armtune contributors"
copyright = "armtune contributors"
release = armtune.__version__
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
]

source_suffix = {".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build"]

myst_enable_extensions = ["colon_fence", "dollarmath"]
myst_heading_anchors = 3

autodoc_default_options = {"members": True, "show-inheritance": False}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autosummary_generate = False
napoleon_google_docstring = False
napoleon_numpy_docstring = True
# Parameter and return types render as text: "ndarray, shape (n,)" is not a cross-reference to the
# many attributes named ``n``.
napoleon_use_param = False
napoleon_use_rtype = False
napoleon_use_ivar = True

# No network at build time: no intersphinx. Unresolved Python cross-references to other projects
# (numpy, scipy) are therefore not checked; MyST links between pages are.
nitpicky = False
# Short names in docstrings ("RobotModel", "n") match objects documented both in a package and in the
# module that defines them; the first match is right for every one.
suppress_warnings = ["ref.python"]

html_theme = "alabaster"
html_title = f"armtune {release}"
