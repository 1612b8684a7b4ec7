"""Sphinx configuration of the ringfold documentation.

Build (warnings are errors, as in the tests)::

    sphinx-build -W --keep-going docs docs/_build/html

The gallery (``docs/examples/``) is executed on every build: each script folds real rings
and draws real figures, so a build takes a minute or so. Generated sources
(``docs/auto_examples/``, ``docs/api/generated/``) are not kept in git.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import ringfold

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))  # the gallery's figure scraper

# The figures are drawn without a display.
os.environ.setdefault("MPLBACKEND", "Agg")

project = "ringfold"
author = "the ringfold developers"
copyright = "the ringfold developers (BSD-3-Clause)"
release = ringfold.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.intersphinx",
    "numpydoc",
    "sphinx_gallery.gen_gallery",
]

templates_path = ["_templates"]
exclude_patterns = ["_build", "examples", "**.ipynb_checkpoints", "auto_examples/*.ipynb", "auto_examples/*.py",
                    "auto_examples/*.zip", "auto_examples/*.json", "auto_examples/*.md5"]
default_role = "code"  # `x` is inline code, as in the docstrings
nitpicky = False

# --- API reference ---------------------------------------------------------------------
autosummary_generate = True
autosummary_ignore_module_all = False  # a module's members are what its __all__ exports
autosummary_imported_members = True    # the package re-exports from private modules
autodoc_default_options = {"member-order": "bysource"}
autodoc_typehints = "none"             # the numpydoc sections say the types
autodoc_inherit_docstrings = False     # an enum's members would repeat Enum's docstring
# A module page leaves out what the top-level page documents already under its own
# canonical name (e.g. ringfold.fe re-exports ringfold.FEOptions from ringfold.fe.options):
# two descriptions of one canonical object are a duplicate-object warning.
def _documented_at_top_level() -> dict[str, list[str]]:
    import importlib

    pages = [line.strip() for line in (HERE / "api" / "modules.rst").read_text().splitlines()
             if line.strip().startswith("ringfold.")]
    skip = {}
    for name in pages:
        module = importlib.import_module(name)
        skip[name] = [member for member in getattr(module, "__all__", ())
                      if member in ringfold.__all__
                      and getattr(getattr(module, member), "__module__", name) != name]
    return skip


autosummary_context = {"documented_at_top_level": _documented_at_top_level()}
numpydoc_show_class_members = False    # each class page lists its own members
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

intersphinx_mapping = {}  # no network: links to other projects' docs stay plain text

# --- gallery ---------------------------------------------------------------------------
sphinx_gallery_conf = {
    "examples_dirs": ["examples"],
    "gallery_dirs": ["auto_examples"],
    "filename_pattern": r"/plot_",       # every plot_*.py is executed
    # the bare-figure scraper first: pyplot closes its figures after scraping them
    "image_scrapers": ("figure_scraper.scrape_bare_figures", "matplotlib"),
    "within_subsection_order": "FileNameSortKey",
    "download_all_examples": False,
    "remove_config_comments": True,
    "abort_on_example_error": True,
    "show_memory": False,
    "min_reported_time": 1,
    "capture_repr": (),                  # show what the scripts print, not the last value
    "reset_modules": ("matplotlib",),
}

# --- HTML ------------------------------------------------------------------------------
html_theme = "pydata_sphinx_theme"
html_title = f"ringfold {release}"
html_static_path = ["_static"]
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "secondary_sidebar_items": ["page-toc"],
    "footer_start": ["copyright"],
    "footer_end": ["sphinx-version"],
}
html_sidebars = {"index": [], "install": [], "quickstart": []}
html_show_sourcelink = False
