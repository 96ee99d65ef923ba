"""Sphinx configuration of the dampedra documentation site.

Build it with ``sphinx-build -W -b html docs docs/_build/html`` (the HTML site) and
``sphinx-build -W -b doctest docs docs/_build/doctest`` (runs every code example).
"""

from __future__ import annotations

import dampedra

project = "dampedra"
author = "The dampedra developers"
copyright = "the dampedra developers, MIT licence"
release = dampedra.__version__
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.doctest",
    "sphinx.ext.mathjax",
    # MathJax ships with the site (copied to _static/mathjax): formulas render offline,
    # with no request to a CDN (the package is in the docs extra)
    "sphinx-mathjax-offline",
    "sphinxarg.ext",
]

source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
exclude_patterns = ["_build"]
myst_enable_extensions = ["dollarmath", "amsmath"]
myst_heading_anchors = 3

napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_rtype = False
napoleon_use_ivar = True
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_default_options = {"members": True, "undoc-members": False}

# Every example is checked: doctest blocks compare their printed output, numbers included.
doctest_global_setup = """
import numpy as np
import dampedra as dd
np.set_printoptions(precision=6, suppress=True)
"""
doctest_default_flags = 0
import doctest as _doctest  # noqa: E402

doctest_default_flags = _doctest.ELLIPSIS | _doctest.NORMALIZE_WHITESPACE

html_theme = "alabaster"
html_static_path: list[str] = []
