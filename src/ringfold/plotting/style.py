"""The figure style every ringfold figure shares: labels, sizes, colours, axes helpers.

Contract: constants and small helpers of the plotting layer only (no figure of its own).
Figures are bare :class:`matplotlib.figure.Figure` objects with constrained layout (no
pyplot registry, no global ``rcParams`` change), ``theta`` axes run from 0 with ticks
at multiples of ``pi/4``, lengths are in units of ``R0``, and every artist that carries
data has a ``gid`` so that :func:`find_artists` finds it without depending on drawing
order.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import matplotlib.figure
import numpy as np

from ..results import FoldResult, Model

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "CENTRELINE_SUBDIVISIONS",
    "COLUMN_FIGSIZE",
    "E1_LABEL",
    "E2_LABEL",
    "E3_LABEL",
    "ENERGY_LABEL",
    "ISOMETRIC_AZIMUTH",
    "ISOMETRIC_ELEVATION",
    "MODEL_LABELS",
    "MOMENT_LABEL",
    "PAGE_WIDTH",
    "SAVE_DPI",
    "THETA_LABEL",
    "angle_axis",
    "axes_or_new",
    "closed_centreline",
    "find_artists",
    "new_figure",
    "require_path",
    "save_figure",
]

THETA_LABEL = r"bending angle $\theta$ (rad)"
MOMENT_LABEL = r"moment $\bar M = M R_0 / GJ$"
ENERGY_LABEL = r"energy $\bar U = U R_0 / GJ$"
E1_LABEL = r"$E_1 / R_0$"
E2_LABEL = r"$E_2 / R_0$"
E3_LABEL = r"$E_3 / R_0$"

#: How each model is named in legends and captions.
MODEL_LABELS = {Model.ROD: "rod", Model.DER: "full ring", Model.FE: "FE"}

#: Hermite subdivisions of each node interval when drawing a centreline.
CENTRELINE_SUBDIVISIONS = 4

#: Resolution of PNG files.
SAVE_DPI = 150

#: Single-column journal figure size in inches.
COLUMN_FIGSIZE = (3.5, 2.7)

#: Journal page width (two columns) in inches.
PAGE_WIDTH = 7.2

#: Isometric view: elevation ``atan(1/sqrt(2))`` above the ``E1-E2`` plane, azimuth 45 deg.
ISOMETRIC_ELEVATION = math.degrees(math.atan(1.0 / math.sqrt(2.0)))
ISOMETRIC_AZIMUTH = 45.0

DEPLOYED_COLOUR = "0.6"
LOADING_COLOUR = "C3"
GUIDE_COLOUR = "0.3"

_ANGLE_TICK_LABELS = (r"$0$", r"$\pi/4$", r"$\pi/2$", r"$3\pi/4$", r"$\pi$")


def new_figure(figsize: tuple[float, float]) -> Figure:
    """A bare figure (no pyplot registry) with constrained layout."""
    return matplotlib.figure.Figure(figsize=figsize, layout="constrained")


def axes_or_new(ax: Axes | None, figsize: tuple[float, float] = COLUMN_FIGSIZE):
    """``(figure, axes, owned)``: the given axes, or a new single-axes figure."""
    if ax is not None:
        return ax.figure, ax, False
    fig = new_figure(figsize)
    return fig, fig.add_subplot(), True


def require_path(result: FoldResult) -> None:
    """Refuse to draw a fold without path points (the message says why the path is empty)."""
    if len(result.path) == 0:
        raise ValueError(f"the fold of {result.ring.description} has an empty path ({result.message}); nothing to plot")


def find_artists(ax: Axes, gid: str) -> list:
    """Artists (lines, collections, texts) on ``ax`` tagged with ``gid``, in drawing order.

    Parameters
    ----------
    ax
        An axes drawn by the plotting layer.
    gid
        A tag listed in the drawing module's docstring.

    Returns
    -------
    list of matplotlib.artist.Artist
    """
    return [a for a in ax.get_children() if a.get_gid() == gid]


def angle_axis(ax: Axes, right: float) -> None:
    """Bending-angle x axis from 0 to ``right`` (``pi`` if not positive), ticks at multiples of pi/4."""
    right = right if right > 0 else math.pi
    ax.set_xlim(0.0, right)
    k = np.arange(5)
    keep = k * math.pi / 4 <= right * (1 + 1e-9)
    ax.set_xticks(k[keep] * math.pi / 4, [_ANGLE_TICK_LABELS[i] for i in k[keep]])
    ax.set_xlabel(THETA_LABEL)


def save_figure(fig: Figure, path, dpi: int = SAVE_DPI):
    """Write ``fig`` to ``path`` atomically (format from the suffix) and release it."""
    from pathlib import Path

    from ..files import atomic_path

    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format=path.suffix.lstrip(".") or "png")
    fig.clear()  # bare figures are not in pyplot's registry: clearing releases them
    return path


def closed_centreline(result: FoldResult, index: int) -> np.ndarray:
    """Closed, smooth centreline at path point ``index`` in units of ``R0``, shape ``(m + 1, 3)``."""
    pts = result.configuration(index).resampled(CENTRELINE_SUBDIVISIONS) / result.ring.R0
    return np.vstack([pts, pts[:1]])
