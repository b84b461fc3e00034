"""Sphinx configuration of the sb3-span docs (MyST Markdown, furo, autodoc, sphinx-gallery).

Build: ``make docs`` (``python -m sphinx -W --keep-going -b html docs docs/_build/html``): warnings are errors.
Set ``SB3_SPAN_DOCS_FAST=1`` to shrink the tutorials' budgets further (CI): the tutorials read it themselves.
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))

import sb3_span  # noqa: E402  (the installed package: registers the env ids)

project = "sb3-span"
author = "sb3-span contributors"
copyright = "2026, sb3-span contributors"
release = version = sb3_span.__version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "matplotlib.sphinxext.plot_directive",
    "sphinx_gallery.gen_gallery",
    "span_envref",
    "span_live_load",
    "span_results",
    "span_planner_tables",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
# experiments/<exp>/**/*.md are the report's fragments, included by the experiment pages
exclude_patterns = [
    "_build",
    "_generated",
    "_ext",
    "experiments/*/*.md",
    "experiments/*/*/*.md",
    "tutorials/GALLERY_HEADER.rst",
    "sg_execution_times.rst",
    "Thumbs.db",
    ".DS_Store",
]
templates_path: list[str] = []

# ---------------------------------------------------------------------------- MyST
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

# ---------------------------------------------------------------------------- autodoc
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_typehints_description_target = "documented_params"
autodoc_default_options = {"show-inheritance": True}  # pages ask for :members: themselves
autodoc_preserve_defaults = True

# ---------------------------------------------------------------------------- plot directive (concepts page)
plot_include_source = False
plot_html_show_source_link = False
plot_html_show_formats = False
plot_formats = [("png", 100)]
plot_rcparams = {"figure.dpi": 100}

# ---------------------------------------------------------------------------- sphinx-gallery (tutorials)
sphinx_gallery_conf = {
    "examples_dirs": "tutorials",
    "gallery_dirs": "auto_tutorials",
    "filename_pattern": r"/plot_",
    "within_subsection_order": "gallery_order.TutorialOrder",
    "download_all_examples": False,
    "abort_on_example_error": True,
    "remove_config_comments": True,
    "min_reported_time": 1,
    "write_computation_times": False,
    "reset_modules": ("matplotlib",),
    "thumbnail_size": (320, 224),
}

# ---------------------------------------------------------------------------- HTML
html_theme = "furo"
html_title = f"sb3-span {release}"
html_static_path: list[str] = []
html_theme_options = {"navigation_with_keys": True}


def _no_foreign_docstrings(app, what, name, obj, options, lines) -> None:
    """Drop docstrings that autodoc borrows from elsewhere for undocumented objects of sb3_span.envs.

    Methods inherit them from Gymnasium / PettingZoo base classes (Google style, not reST: they break the ``-W``
    build; our ``reset``, ``step`` etc. follow the standard API, which the pages describe), and module-level
    data without a ``#:`` comment gets the docstring of its type.
    """
    if not name.startswith("sb3_span.envs."):
        return
    if what in ("method", "function") and getattr(obj, "__doc__", "x") is None:
        lines[:] = [f"``{name.rsplit('.', 1)[-1]}`` of the standard API (see the environment pages)."] if lines else []
    elif what in ("data", "attribute") and lines and type(obj).__doc__ and lines[0] == type(obj).__doc__.splitlines()[0]:
        lines[:] = []  # an undocumented dict / tuple would show the docstring of ``dict`` / ``tuple``


def setup(app):
    app.connect("autodoc-process-docstring", _no_foreign_docstrings)
