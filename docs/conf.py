"""Sphinx configuration of the sb3-stabq documentation (``sphinx-build -W docs docs/_build``)."""

import importlib.metadata

project = "sb3-stabq"
author = "sb3-stabq developers"
release = importlib.metadata.version("sb3-stabq")
extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.doctest",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
]
myst_enable_extensions = ["dollarmath"]
myst_heading_anchors = 3
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
exclude_patterns = ["_build"]
html_theme = "sphinx_rtd_theme"
html_title = f"sb3-stabq {release}"
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_default_options = {"show-inheritance": True}
# SB3's own classes are documented by SB3; the parameters of theirs that ours inherit are described there.
autodoc_inherit_docstrings = False
doctest_global_setup = """
import os
os.environ.setdefault("OMP_NUM_THREADS", "1")
import torch
torch.set_num_threads(1)
"""
suppress_warnings = ["myst.header"]
