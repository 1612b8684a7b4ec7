"""The figure that compares the models' folds of one ring: curves overlaid, folded shapes.

Contract: reads stored :class:`~ringfold.results.FoldResult` objects (any models, by
label) and draws; the table of differences is :func:`ringfold.compare.compare`.
"""

from __future__ import annotations

import math

import matplotlib.colors
import numpy as np

from .. import shape
from ..results import FoldResult
from .fold import plot_energy, plot_moment
from .style import CENTRELINE_SUBDIVISIONS, new_figure

__all__ = ["plot_comparison"]


def _folded_outline(result: FoldResult):
    """Folded centreline in its own best-fit plane, units of R0: centred on its centroid,
    turned so that loading corner A points up, mirrored so that it runs counterclockwise.
    Models may place and orient the folded ring differently in space (the full-ring model
    leaves it free); this makes their outlines comparable."""
    pts = result.configuration(-1).resampled(CENTRELINE_SUBDIVISIONS)
    q = shape.project_to_plane(pts) / result.ring.R0
    a = q[0]  # the resampled outline starts at corner A
    angle = math.pi / 2 - math.atan2(a[1], a[0])
    rot = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    q = q @ rot.T
    x, y = q[:, 0], q[:, 1]
    if np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) < 0:
        q[:, 0] = -q[:, 0]
    return np.vstack([q, q[:1]])


def plot_comparison(results: dict[str, FoldResult]):
    """Moment and energy curves of all models overlaid, and their folded shapes.

    Returns
    -------
    matplotlib.figure.Figure
        Three panels: ``M_bar(theta)``, ``U_bar(theta)`` (one colour per model, labelled
        with its key in ``results``) and the folded centrelines, each in its own plane
        (units of ``R0``, centred, corner ``A`` up).
    """
    fig = new_figure((10.5, 3.4))
    ax_m, ax_u, ax_s = fig.subplots(1, 3)
    styles = ("-", "--", ":", "-.")
    for k, (label, result) in enumerate(results.items()):
        colour = matplotlib.colors.to_hex(f"C{k}")  # a cycle may not hold "Cn" references
        # the plotting functions take the next colour of the axes' cycle: one model, one colour
        ax_m.set_prop_cycle(color=[colour])
        ax_u.set_prop_cycle(color=[colour])
        plot_moment(result, ax=ax_m, label=label)
        plot_energy(result, ax=ax_u, label=label)
        q = _folded_outline(result)
        ax_s.plot(q[:, 0], q[:, 1], color=colour, ls=styles[k % len(styles)], lw=1.2, label=label, gid="folded")
    first = next(iter(results.values()))
    x0, x1 = ax_s.get_xlim()
    y0, y1 = ax_s.get_ylim()
    # three straight-line loops fold into a sliver: stretch it across the panel, and say so
    stretched = (x1 - x0) < 0.25 * (y1 - y0)
    ax_s.set_aspect("auto" if stretched else "equal")
    ax_s.set_xlabel(r"in-plane $x / R_0$" + (" (stretched)" if stretched else ""))
    ax_s.set_ylabel(r"in-plane $y / R_0$ (corner A up)")
    ax_s.set_title(rf"folded, $\theta = {math.degrees(float(first.path.theta[-1])):.0f}^\circ$", fontsize="medium")
    ax_s.legend(fontsize="small", frameon=False, loc="upper right")
    fig.suptitle(first.ring.description, fontsize="medium")
    return fig
