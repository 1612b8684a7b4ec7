"""A sphinx-gallery image scraper for ringfold's bare matplotlib figures.

ringfold's plotting layer returns :class:`matplotlib.figure.Figure` objects that are not
registered with pyplot (no global state; see :mod:`ringfold.plotting`), so the default
matplotlib scraper, which asks pyplot for its open figures, cannot see them. This
scraper looks at the names an example's code block has bound: every bare figure that
is new since the previous block is saved as a PNG and shown under the block. Figures
made through pyplot are left to the default scraper (configured next to this one).
"""

from __future__ import annotations

import weakref
from pathlib import PurePosixPath

from matplotlib.figure import Figure
from sphinx_gallery.scrapers import figure_rst

__all__ = ["scrape_bare_figures"]

# Figures already shown; weak, so that a finished example's figures can be released.
_shown: weakref.WeakSet = weakref.WeakSet()


def _bare_figures(namespace: dict) -> list[Figure]:
    found = []
    for value in list(namespace.values()):
        if isinstance(value, Figure) and value.canvas.manager is None and value not in _shown:
            if all(value is not f for f in found):
                found.append(value)
    return found


def scrape_bare_figures(block, block_vars, gallery_conf, **kwargs) -> str:
    """Save the block's new bare figures; return the reST that shows them."""
    images = []
    iterator = block_vars["image_path_iterator"]
    for fig in _bare_figures(block_vars["example_globals"]):
        path = PurePosixPath(next(iterator))
        fig.savefig(path, dpi=110)
        _shown.add(fig)
        title = fig.get_suptitle() if hasattr(fig, "get_suptitle") else ""
        images.append(figure_rst([path], gallery_conf["src_dir"], title))
    return "".join(images)
