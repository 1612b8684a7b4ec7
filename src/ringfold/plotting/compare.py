"""The figure that compares the models' folds of one ring: curves, their differences, shapes.

Contract: reads stored :class:`~ringfold.results.FoldResult` objects (any models, by
label) and draws; the table of differences is :func:`ringfold.compare.compare`. Models
are named by :data:`~ringfold.plotting.style.MODEL_LABELS`, curves are the paths' Hermite
interpolants (:func:`~ringfold.plotting.style.path_curve`), differences are taken on one
``theta`` grid (:func:`~ringfold.plotting.style.curve_on_grid`), and the folded shapes are
drawn like every 2-D shape of the package (:func:`~ringfold.plotting.style.plane_outline`).
Data artists carry a ``gid``: ``"moment"``, ``"energy"`` (via :mod:`ringfold.plotting.fold`),
``"moment-difference"``, ``"energy-difference"`` and ``"folded"``.
"""

from __future__ import annotations

import math

import matplotlib.colors
import numpy as np

from ..results import FoldResult, Model
from .fold import plot_energy, plot_moment
from .style import (GUIDE_COLOUR, LABELS, U_LABEL, V_LABEL, angle_axis, design_title, frame_shapes,
                    model_label, new_figure, plane_outline)
from .style import curve_on_grid as _curve_on_grid

__all__ = ["DIFFERENCE_POINTS", "plot_comparison"]

#: Points of the common ``theta`` grid the differences are drawn on.
DIFFERENCE_POINTS = 600

#: A folded outline thinner than this fraction of its length is drawn with ``v`` stretched.
SLIVER = 0.25


def _names(results: dict[str, FoldResult]) -> dict[str, str]:
    """Legend name of every result: the model's shared name, the key when two share a model."""
    models = [r.model for r in results.values()]
    out = {}
    for key, result in results.items():
        name = model_label(result.model)
        out[key] = name if models.count(result.model) == 1 else f"{name} ({key})"
    return out


def _stretch(outlines) -> int:
    """Integer factor (1, 2, 5, 10, 20, ...) by which ``v`` is drawn stretched so that slivers show."""
    u = max(float(np.ptp(q[:, 0])) for q in outlines)
    v = max(float(np.ptp(q[:, 1])) for q in outlines)
    if v <= 0.0 or v >= SLIVER * u:
        return 1
    want = 0.5 * u / v
    factor = 1
    for f in (2, 5, 10, 20, 50, 100, 200, 500, 1000):
        if f <= want:
            factor = f
    return factor


def plot_comparison(results: dict[str, FoldResult], reference: str | None = None):
    """Moment and energy curves of all models, their differences from a reference, the folded shapes.

    Parameters
    ----------
    results
        Folds of one ring by label (``{"rod": ..., "der": ..., "fe": ...}``); each is
        named in the legend by its model (:data:`~ringfold.plotting.style.MODEL_LABELS`).
    reference
        Key of the model the others are compared with (default: the rod model's key if
        there is one, else the first).

    Returns
    -------
    matplotlib.figure.Figure
        Five panels: ``M_bar(theta)`` and ``U_bar(theta)`` overlaid (one colour per
        model), under each the difference of every other model from the reference on
        one ``theta`` grid (:data:`DIFFERENCE_POINTS` points over the angles all models
        reached; NaN where a curve turns back in ``theta``), and the folded centrelines,
        each in its own plane (units of ``R0``, centred, long axis horizontal), ``v``
        drawn stretched by an integer factor named in its label when the fold is a sliver.
    """
    if not results:
        raise ValueError("no fold to compare")
    if reference is None:
        reference = next((k for k, r in results.items() if r.model is Model.ROD), next(iter(results)))
    if reference not in results:
        raise ValueError(f"reference {reference!r} is not one of the results {list(results)}")
    names = _names(results)
    fig = new_figure((10.5, 5.4))
    axes = fig.subplot_mosaic([["m", "u", "s"], ["dm", "du", "s"]], height_ratios=(1.6, 1.0))
    ax_m, ax_u, ax_s, ax_dm, ax_du = (axes[k] for k in ("m", "u", "s", "dm", "du"))
    styles = ("-", "--", ":", "-.")
    colours = {}
    outlines = {}
    for k, (key, result) in enumerate(results.items()):
        colour = matplotlib.colors.to_hex(f"C{k}")  # a cycle may not hold "Cn" references
        colours[key] = colour
        # the plotting functions take the next colour of the axes' cycle: one model, one colour
        ax_m.set_prop_cycle(color=[colour])
        ax_u.set_prop_cycle(color=[colour])
        plot_moment(result, ax=ax_m, label=names[key])
        plot_energy(result, ax=ax_u, label=names[key])
        outlines[key] = plane_outline(result, -1)
    # differences on one grid over the angles every model reached
    ref = results[reference]
    right = min(float(np.nanmax(r.path.theta)) for r in results.values())
    grid = np.linspace(0.0, right, DIFFERENCE_POINTS)
    for quantity, ax, ylabel in (("moment", ax_dm, LABELS["moment_difference"]),
                                 ("energy", ax_du, LABELS["energy_difference"])):
        base = _curve_on_grid(ref, quantity, grid)
        for k, (key, result) in enumerate(results.items()):
            if key == reference:
                continue
            diff = _curve_on_grid(result, quantity, grid) - base
            ax.plot(grid, diff, color=colours[key], lw=1.2, ls=styles[k % len(styles)],
                    gid=f"{quantity}-difference", label=f"{names[key]} $-$ {names[reference]}")
        ax.axhline(0.0, color=GUIDE_COLOUR, lw=0.5, zorder=0.5)
        angle_axis(ax, max(float(np.nanmax(r.path.theta)) for r in results.values()))
        ax.set_ylabel(ylabel + f" from the {names[reference]}")
        if len(results) > 1:
            ax.legend(fontsize="x-small", frameon=False)
    for ax in (ax_m, ax_u):
        ax.set_xlabel("")
    # the folded shapes, each in its own plane; a sliver is drawn with v stretched, and says so
    for k, (key, q) in enumerate(outlines.items()):
        ax_s.plot(q[:, 0], q[:, 1], color=colours[key], ls=styles[k % len(styles)], lw=1.2, label=names[key],
                  gid="folded")
    factor = _stretch(list(outlines.values()))
    frame_shapes(ax_s, list(outlines.values()))
    u_half = ax_s.get_xlim()[1]
    v_half = max(float(np.max(np.abs(q[:, 1]))) for q in outlines.values()) * 1.3 or u_half
    if factor > 1:
        ax_s.set_ylim(-v_half, v_half)
        ax_s.set_aspect(factor)  # one unit of v is drawn `factor` times as long as one of u
        ax_s.set_ylabel(V_LABEL + rf" (stretched $\times{factor}$)")
    else:
        ax_s.set_ylabel(V_LABEL)
    ax_s.set_xlabel(U_LABEL)
    first = next(iter(results.values()))
    ax_s.set_title(rf"folded, $\theta = {math.degrees(float(first.path.theta[-1])):.0f}^\circ$", fontsize="medium")
    ax_s.legend(fontsize="small", frameon=False, loc="upper center", bbox_to_anchor=(0.5, -0.22), ncols=1)
    fig.suptitle(design_title(first, model=[r.model for r in results.values()]), fontsize="medium")
    return fig
