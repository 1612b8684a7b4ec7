"""Figures of a stored fold: moment and energy curves, folded shapes, 3D snapshots.

Contract: every function here reads a :class:`~ringfold.fold.FoldResult` that was
already computed (its path columns and the configurations it stores) and the
interpretation of :mod:`ringfold.analysis`; nothing here solves an equilibrium again.
Figures are built with the object-oriented matplotlib API on bare
:class:`matplotlib.figure.Figure` objects, so no pyplot state, GUI or backend switch is
involved and everything works headless; a caller who wants a window or a notebook
display can pass an ``Axes`` of their own (from ``plt.subplots()``) instead.

Conventions: ``theta`` in rad from the flat ring (0) to the fully folded one (``pi``);
``M_bar = M R0 / GJ`` is the twisting moment at a loading point, ``U_bar = U R0 / GJ``
the strain energy of the whole ring; lengths are drawn in units of ``R0``. Curves are
drawn from the path's cubic Hermite interpolant (:func:`~ringfold.plotting.style.path_curve`:
through every path point, no kinks between them). 2-D shapes are drawn the one way every
figure of the package draws them (:func:`~ringfold.plotting.style.plane_outline`): each
ring in its own best-fit plane, centred on its centroid, long axis horizontal, axes
``u / R0`` and ``v / R0`` with equal aspect. 3-D views show the ring in the global basis
``E1, E2, E3`` (the deployed ring in the ``E2-E3`` plane), each configuration centred on
its centroid. A figure made here (no ``ax`` passed) is titled with the design that was
run (:func:`~ringfold.plotting.style.design_title`).

Every artist that carries data is tagged with a ``gid`` (``"moment"``,
``"snapping-point"``, ``"zero-line"``, ``"energy"``, ``"force-free-energy"``,
``"stable-equilibrium"``, ``"unstable-equilibrium"``, ``"deployed"``, ``"folded"``,
``"centreline"``, ``"loading-points"``, ``"loading-labels"``, ``"ribbon"``, ``"scale-bar"``) so that callers and tests can find
it with :func:`find_artists` without depending on drawing order.

What this module does not do: it does not compute folds, does not change global
matplotlib state (``rcParams``, the backend, pyplot's figure registry) and never calls
``plt.show()``. Like everything that imports matplotlib, it lives in the plotting layer,
which no computing module imports.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from mpl_toolkits.mplot3d import Axes3D  # noqa: F401  (registers the "3d" projection)
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from .. import analysis
from ..results import FoldResult
from .style import (CENTRELINE_SUBDIVISIONS, DEPLOYED_COLOUR, E1_LABEL, E2_LABEL, E3_LABEL, ENERGY_LABEL,
                    GUIDE_COLOUR, ISOMETRIC_AZIMUTH, ISOMETRIC_ELEVATION, LOADING_COLOUR, MOMENT_LABEL, THETA_LABEL,
                    angle_axis, axes_or_new, closed_centreline, design_title, find_artists, format_value, frame_shapes,
                    new_figure, outline_centroid, path_curve, plane_outline, require_path, save_figure)

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "plot_energy",
    "plot_fold_report",
    "plot_moment",
    "plot_shapes",
    "plot_snapshots",
    "save_figures",
    "warm_up",
]


def _legend_label(ax: Axes, text: str) -> str:
    """``text`` the first time it is used on ``ax``, hidden from the legend afterwards."""
    used = {a.get_label() for a in ax.get_children()}
    return text if text not in used else "_" + text


def _angle_axis(ax: Axes, gids: tuple[str, ...]) -> None:
    """:func:`~ringfold.plotting.style.angle_axis` up to the largest theta drawn by the ``gids`` lines."""
    right = 0.0
    for gid in gids:
        for line in find_artists(ax, gid):
            x = np.asarray(line.get_xdata(), dtype=float)
            if x.size:
                right = max(right, float(np.nanmax(x)))
    angle_axis(ax, right)


def _refresh_legend(ax: Axes, loc: str = "best") -> None:
    """Legend of the labelled artists, the curves first and the markers and guides after."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        order = sorted(range(len(handles)), key=lambda i: handles[i].get_gid() not in ("moment", "energy"))
        handles = [handles[i] for i in order]
        labels = [labels[i] for i in order]
        ax.legend(handles, labels, loc=loc, fontsize="small", frameon=False)


def _closed(points: np.ndarray) -> np.ndarray:
    return np.vstack([points, points[:1]])


# --- curves ----------------------------------------------------------------------------

def _title(fig, result: FoldResult) -> None:
    """The design title of a figure this module made (small: the figures are one column wide)."""
    wide = fig.get_figwidth() > 5.0
    fig.suptitle(design_title(result, wrap=not wide), fontsize="small")


def _curve(result: FoldResult, ax: Axes | None, quantity: str, label: str | None):
    """``(figure, axes, owned, line)``: the path's ``<quantity>_bar`` against theta, tagged ``quantity``.

    Drawn from the path's Hermite interpolant (:func:`~ringfold.plotting.style.path_curve`).
    """
    require_path(result)
    fig, ax, owned = axes_or_new(ax)
    theta, y = path_curve(result, quantity)
    (line,) = ax.plot(theta, y, lw=1.4, label=label if label is not None else "_nolegend_", gid=quantity)
    if owned:
        _title(fig, result)
    return fig, ax, owned, line


def plot_moment(result: FoldResult, ax: Axes | None = None, label: str | None = None):
    """Moment ``M_bar`` against the bending angle, with the snapping point.

    Calling it again on the same ``ax`` with another result overlays the curves (each
    in the next colour of the cycle); the zero line is drawn once.

    Parameters
    ----------
    result
        A stored fold.
    ax
        Axes to draw into; a new single-column figure when omitted.
    label
        Legend entry of the curve (none when omitted).

    Returns
    -------
    matplotlib.figure.Figure or matplotlib.axes.Axes
        The new figure, or ``ax`` when one was passed.
    """
    fig, ax, owned, line = _curve(result, ax, "moment", label)
    if not find_artists(ax, "zero-line"):
        ax.axhline(0.0, color=GUIDE_COLOUR, lw=0.5, zorder=0.5, gid="zero-line", label="_nolegend_")
    snap = analysis.snapping_point(result)
    if math.isfinite(snap.theta):
        ax.plot([snap.theta], [snap.moment_bar], ls="none", marker="v", ms=6, color=line.get_color(),
                mec="k", mew=0.6, zorder=3, gid="snapping-point", label=_legend_label(ax, "snapping point"))
    _angle_axis(ax, ("moment",))
    ax.set_ylabel(MOMENT_LABEL)
    _refresh_legend(ax)
    return fig if owned else ax


def plot_energy(result: FoldResult, ax: Axes | None = None, label: str | None = None):
    """Strain energy ``U_bar`` against the bending angle, with the unloaded equilibria.

    Unloaded equilibria (``M = 0``, from :func:`ringfold.analysis.unloaded_equilibria`)
    are marked filled when stable and hollow when unstable; a dashed horizontal line
    marks the energy of the force-free folded ring, ``8 pi^2 alpha R0 / L_ring``
    (:func:`ringfold.analysis.force_free_folded_energy`), in the curve's colour. Repeated
    calls on the same ``ax`` overlay. Parameters and return value as for :func:`plot_moment`.
    """
    fig, ax, owned, line = _curve(result, ax, "energy", label)
    colour = line.get_color()
    force_free = analysis.force_free_folded_energy(result)
    if force_free is not None:  # none for a ring resting out of plane or twisted
        ax.axhline(force_free, color=colour, ls="--", lw=0.8, zorder=0.5, gid="force-free-energy",
                   label=_legend_label(ax, r"force-free fold $8\pi^2 \alpha R_0 / L_\mathrm{ring}$"))
    eqs = analysis.unloaded_equilibria(result)
    stable = [(e.theta, e.energy_bar) for e in eqs if e.stable]
    unstable = [(e.theta, e.energy_bar) for e in eqs if not e.stable]
    if stable:
        th, U = np.array(stable).T
        ax.plot(th, U, ls="none", marker="o", ms=5, color=colour, mec="k", mew=0.6, zorder=3,
                clip_on=False, gid="stable-equilibrium", label=_legend_label(ax, "stable, $M = 0$"))
    if unstable:
        th, U = np.array(unstable).T
        ax.plot(th, U, ls="none", marker="o", ms=5, mfc="none", mec=colour, mew=1.0, zorder=3,
                clip_on=False, gid="unstable-equilibrium", label=_legend_label(ax, "unstable, $M = 0$"))
    _angle_axis(ax, ("energy",))
    ax.set_ylabel(ENERGY_LABEL)
    _refresh_legend(ax, "upper left")  # the energy rises from zero: that corner is empty
    return fig if owned else ax


# --- shapes ----------------------------------------------------------------------------

def plot_shapes(result: FoldResult, ax: Axes | None = None, shape: analysis.FoldedShape | None = None):
    """Deployed and folded centrelines, each in its own plane, centred and framed.

    Both rings are drawn by :func:`~ringfold.plotting.style.plane_outline` (best-fit
    plane, centred on the centroid, long axis horizontal, loading corner ``A`` on the
    positive ``u`` side), in units of ``R0`` with equal aspect: the deployed ring (first
    path point) grey, the folded one (last path point) in colour; the loading corners
    ``A`` and ``B`` of the folded ring are marked. The axes title gives the loop count
    and packing ratio of the folded state (:func:`ringfold.analysis.folded_shape`). A fold
    with self-contact marks where its strands touch at the end
    (:func:`ringfold.analysis.end_contacts`).

    Parameters
    ----------
    result
        A stored fold.
    ax
        Axes to draw into; a new single-column figure when omitted.
    shape
        ``analysis.folded_shape(result)`` if the caller has it already (computed here otherwise).

    Returns
    -------
    matplotlib.figure.Figure or matplotlib.axes.Axes
        The new figure, or ``ax`` when one was passed.
    """
    require_path(result)
    fig, ax, owned = axes_or_new(ax, (3.5, 3.6))
    deployed = plane_outline(result, 0)
    last = len(result.path) - 1
    folded = plane_outline(result, last)
    theta_end = math.degrees(float(result.path.theta[last]))
    ax.plot(deployed[:, 0], deployed[:, 1], color=DEPLOYED_COLOUR, lw=1.0, gid="deployed",
            label=r"deployed, $\theta = 0^\circ$")
    ax.plot(folded[:, 0], folded[:, 1], color="C0", lw=1.4, gid="folded",
            label=rf"folded, $\theta = {theta_end:.0f}^\circ$")
    # the outline starts at node 0 (corner A); node n // 2 (corner B) is CENTRELINE_SUBDIVISIONS per node on
    n = len(result.node_s)
    ab = folded[[0, CENTRELINE_SUBDIVISIONS * (n // 2)]]
    ax.plot(ab[:, 0], ab[:, 1], ls="none", marker="o", ms=3.5, color=LOADING_COLOUR, zorder=3,
            gid="loading-points", label="loading points A, B")
    touching = analysis.end_contacts(result)
    if touching:
        # outline vertex k sits CENTRELINE_SUBDIVISIONS per node interval along node_s
        s_nodes = np.append(result.node_s, result.ring.length)
        where = []
        for c in touching:
            arc = c.s[0] * result.ring.length
            k = min(int(np.searchsorted(s_nodes, arc, side="right")) - 1, n - 1)
            frac = (arc - s_nodes[k]) / (s_nodes[k + 1] - s_nodes[k])
            where.append(folded[int(round(CENTRELINE_SUBDIVISIONS * (k + frac))) % (len(folded) - 1)])
        where = np.array(where)
        ax.plot(where[:, 0], where[:, 1], ls="none", marker="x", ms=4.0, mew=0.9, color="k", zorder=4,
                gid="touching", label=f"strands touch ({len(touching)})")
    shape = shape if shape is not None else analysis.folded_shape(result)
    if shape.planarity > analysis.PLANAR_TOLERANCE:
        # no plane to count loops or measure a packing ratio in (as the summary says)
        ax.set_title(f"not flat (planarity {shape.planarity:.2f}): no loop count", fontsize="medium")
    else:
        loops = f"{shape.loops} loop" + ("" if shape.loops == 1 else "s")
        ax.set_title(f"{loops}, packing ratio {shape.packing_ratio:.3f}", fontsize="medium")
    frame_shapes(ax, [deployed, folded])
    ax.legend(fontsize="small", frameon=False, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncols=2)
    if owned:
        _title(fig, result)
    return fig if owned else ax


# --- 3D views --------------------------------------------------------------------------

def _centred_centreline(result: FoldResult, index: int) -> np.ndarray:
    """:func:`~ringfold.plotting.style.closed_centreline` moved so that its centroid is the origin."""
    line = closed_centreline(result, index)
    return line - outline_centroid(line)


def _half_width(result: FoldResult, indices: Sequence[int]) -> float:
    """Half side of a cube about the origin holding all the centred centrelines (units of R0)."""
    extent = max(float(np.max(np.abs(_centred_centreline(result, i)))) for i in indices)
    return 1.05 * extent if extent > 0 else 1.0


def _nice_length(limit: float) -> float:
    """The largest of 1, 0.5, 0.2, 0.1, ... times a power of ten not above ``limit``."""
    exponent = math.floor(math.log10(limit))
    for mantissa in (5.0, 2.0, 1.0):
        if mantissa * 10.0**exponent <= limit:
            return mantissa * 10.0**exponent
    return 10.0**exponent


def _scale_bar(ax, half_width: float, fontsize: str = "x-small") -> None:
    """A bar along ``E2`` on the front bottom edge of the cube, labelled with its length in R0."""
    length = _nice_length(0.9 * half_width)
    x, z = half_width, -half_width
    y0 = -half_width + 0.05 * half_width
    ax.plot([x, x], [y0, y0 + length], [z, z], color="k", lw=2.0, solid_capstyle="butt", gid="scale-bar")
    ax.text(x, y0 + 0.5 * length, z, rf"${format_value(length)}\,R_0$", fontsize=fontsize, ha="right", va="top",
            gid="scale-bar")


def _label_loading_points(ax, ab: np.ndarray) -> None:
    """Names ``A`` and ``B`` next to the loading points, pushed apart on the screen.

    Each label sits a few points away from its point, ``A`` on the side away from ``B``
    and ``B`` away from ``A`` (along their projected separation, or up-left/down-right
    when they project onto one another), aligned so that the text extends away from the
    other point: the two labels never overlap.
    """
    from matplotlib.transforms import offset_copy
    from mpl_toolkits.mplot3d import proj3d

    M = ax.get_proj()
    (xa, xb), (ya, yb), _ = proj3d.proj_transform(ab[:, 0], ab[:, 1], ab[:, 2], M)
    d = np.array([xb - xa, yb - ya])
    norm = float(np.hypot(*d))
    xr = np.diff(proj3d.proj_transform(*np.array([[-1.0, 0, 0], [1.0, 0, 0]]).T, M)[0])[0]
    if norm < 0.05 * abs(xr or 1.0):
        d = np.array([1.0, -1.0]) / math.sqrt(2.0)
    else:
        d = d / norm
    for name, point, sign in (("A", ab[0], -1.0), ("B", ab[1], 1.0)):
        dx, dy = sign * d
        ha = "left" if dx > 0.35 else "right" if dx < -0.35 else "center"
        va = "bottom" if dy > 0.35 else "top" if dy < -0.35 else "center"
        offset = offset_copy(ax.transData, fig=ax.figure, x=4.0 * dx, y=4.0 * dy, units="points")
        ax.text(point[0], point[1], point[2], name, fontsize="small", color=LOADING_COLOUR, ha=ha, va=va,
                transform=offset, gid="loading-labels")


def _draw_3d(ax, result: FoldResult, index: int, half_width: float, ribbon: bool, *,
             scale_bar: bool = False) -> None:
    """Centreline (and optionally the strip) at path point ``index`` on a 3D axes, centred on its centroid."""
    R0 = result.ring.R0
    line = closed_centreline(result, index)
    centre = outline_centroid(line)
    line = line - centre
    ax.plot(line[:, 0], line[:, 1], line[:, 2], color="C0", lw=1.2, gid="centreline")
    conf = result.configuration(index)
    if ribbon:
        half = 0.5 * result.section.height / R0
        p = _closed(conf.points / R0) - centre
        e1 = _closed(conf.frames[:, 0])
        lo, hi = p - half * e1, p + half * e1
        quads = np.stack([lo[:-1], lo[1:], hi[1:], hi[:-1]], axis=1)
        strip = Poly3DCollection(quads, facecolor="C0", edgecolor="none", alpha=0.35)
        strip.set_gid("ribbon")
        ax.add_collection3d(strip)
    pts = conf.points / R0 - centre
    ab = pts[[0, len(pts) // 2]]
    ax.plot(ab[:, 0], ab[:, 1], ab[:, 2], ls="none", marker="o", ms=3.5, color=LOADING_COLOUR,
            gid="loading-points")
    lim = (-half_width, half_width)
    ax.set_xlim(lim)
    ax.set_ylim(lim)
    ax.set_zlim(lim)
    ax.set_box_aspect((1.0, 1.0, 1.0))
    ax.set_proj_type("ortho")
    ax.view_init(elev=ISOMETRIC_ELEVATION, azim=ISOMETRIC_AZIMUTH)
    _label_loading_points(ax, ab)
    if scale_bar:
        _scale_bar(ax, half_width)
    ticks = [-1.0, 0.0, 1.0] if half_width >= 1.0 else [-0.5, 0.0, 0.5]
    ax.set_xticks(ticks)
    ax.set_yticks(ticks)
    ax.set_zticks(ticks)
    ax.tick_params(labelsize="x-small", pad=0)
    ax.set_xlabel(E1_LABEL, fontsize="small", labelpad=-6)
    ax.set_ylabel(E2_LABEL, fontsize="small", labelpad=-6)
    ax.set_zlabel(E3_LABEL, fontsize="small", labelpad=-6)


def _theta_title(result: FoldResult, index: int) -> str:
    return rf"$\theta = {math.degrees(float(result.path.theta[index])):.0f}^\circ$"


def plot_snapshots(result: FoldResult, thetas: Sequence[float] | None = None, fig: Figure | None = None, *,
                   ribbon: bool = False, scale_bar: bool = False) -> Figure:
    """A row of isometric 3D views of the whole ring at several bending angles.

    Each panel shows the centreline at the stored path point nearest to the requested
    angle (:meth:`FoldResult.index_at`), centred on its centroid, with the loading
    corners ``A`` (first point of the configuration) and ``B`` (middle point) marked and
    named (the names pushed apart so that they never overlap); all panels share the same
    cube of limits (units of ``R0``) and are titled with the angle of the point drawn, in
    degrees. A new figure is titled with the design (:func:`~ringfold.plotting.style.design_title`).

    Parameters
    ----------
    result
        A stored fold.
    thetas
        Bending angles in rad; default five values evenly from 0 to the last angle of
        the path.
    fig
        Figure to draw into (panels are added to it); a new one when omitted.
    ribbon
        Also draw the strip as a ribbon, centreline ``+- h/2 e1`` at true scale.
    scale_bar
        Also draw a scale bar along ``E2`` in each panel (gid ``"scale-bar"``), labelled
        with its length in ``R0`` (for panels drawn without tick labels).

    Returns
    -------
    matplotlib.figure.Figure
    """
    require_path(result)
    if thetas is None:
        thetas = np.linspace(0.0, float(result.path.theta[-1]), 5)
    thetas = np.atleast_1d(np.asarray(thetas, dtype=float))
    if thetas.size == 0:
        raise ValueError("thetas is empty: give at least one bending angle")
    indices = [result.index_at(float(t)) for t in thetas]
    if fig is None:
        fig = new_figure((2.3 * len(indices), 2.85))
        # constrained layout under-estimates the extent of 3D axis labels: pad the sides
        fig.get_layout_engine().set(w_pad=0.12, h_pad=0.06)
        _title(fig, result)
    half_width = _half_width(result, indices)
    for k, index in enumerate(indices):
        ax = fig.add_subplot(1, len(indices), k + 1, projection="3d")
        _draw_3d(ax, result, index, half_width, ribbon, scale_bar=scale_bar)
        ax.set_title(_theta_title(result, index), fontsize="medium")
    return fig


def plot_fold_report(result: FoldResult) -> Figure:
    """One 2x2 summary figure: moment, energy, the shapes and a 3D view of the fold.

    Parameters
    ----------
    result
        A stored fold.

    Returns
    -------
    matplotlib.figure.Figure
    """
    require_path(result)
    fig = new_figure((7.2, 6.4))
    ax_m = fig.add_subplot(2, 2, 1)
    ax_u = fig.add_subplot(2, 2, 2)
    ax_s = fig.add_subplot(2, 2, 3)
    ax_3 = fig.add_subplot(2, 2, 4, projection="3d")
    plot_moment(result, ax=ax_m)
    plot_energy(result, ax=ax_u)
    plot_shapes(result, ax=ax_s)
    last = len(result.path) - 1
    _draw_3d(ax_3, result, last, _half_width(result, [0, last]), ribbon=False)
    ax_3.set_title("folded, " + _theta_title(result, last), fontsize="medium")
    status = "" if result.status.ok else f" ({result.status.value})"
    fig.suptitle(design_title(result) + status, fontsize="medium")
    return fig


def save_figures(result: FoldResult, folder, *, processes: int = 1,
                 shape: analysis.FoldedShape | None = None) -> dict[str, Path]:
    """Write the standard figures of a fold as PNG files.

    Parameters
    ----------
    result
        A stored fold.
    folder
        Directory (created with its parents if missing).
    processes
        ``2``: draw the snapshots figure (the slowest) in a forked copy of this process
        while this one draws the other three, about halving the wall time on two free
        cores. Only where forking is safe: a POSIX system and a process running no other
        thread (a command-line run, not a server or a Dask worker); otherwise, or if the
        copy fails, everything is drawn here. The files are the same either way.
    shape
        ``analysis.folded_shape(result)`` if the caller has it already (for the shapes figure).

    Returns
    -------
    dict of str to pathlib.Path
        ``{"moment", "energy", "shapes", "snapshots"}`` mapped to ``<name>.png`` in
        ``folder``.
    """
    require_path(result)
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    makers = {"moment": plot_moment, "energy": plot_energy,
              "shapes": lambda r: plot_shapes(r, shape=shape), "snapshots": plot_snapshots}
    paths = {name: folder / f"{name}.png" for name in makers}
    elsewhere = ("snapshots",) if processes > 1 and _can_fork() else ()
    child = _fork_drawing(result, {name: makers[name] for name in elsewhere}, paths) if elsewhere else None
    for name, make in makers.items():
        if name not in elsewhere:
            save_figure(make(result), paths[name])
    if child is not None:
        import os

        _, status = os.waitpid(child, 0)
        if status != 0:  # the copy failed: draw its figures here
            for name in elsewhere:
                save_figure(makers[name](result), paths[name])
    return paths


def warm_up(stop: Callable[[], bool] = lambda: False) -> None:
    """Draw a small 2D and 3D figure with mathtext into memory and throw it away.

    matplotlib loads fonts, builds its text and 3D machinery and fills its caches on the
    first figure a process draws (about 0.1 s per figure type on the reference machine);
    a process that will draw later (the command line's figure process) can pay that while
    it waits. ``stop()`` is asked first; if it says ``True`` nothing is drawn. Changes no
    state that alters a later figure.
    """
    import io

    if stop():
        return

    fig = new_figure((2.0, 1.5))
    ax = fig.add_subplot(1, 2, 1)
    ax.plot([0.0, 1.0], [0.0, 1.0])
    ax.set_xlabel(THETA_LABEL)
    ax.set_ylabel(MOMENT_LABEL)
    ax3 = fig.add_subplot(1, 2, 2, projection="3d")
    ax3.plot([0.0, 1.0], [0.0, 1.0], [0.0, 1.0])
    ax3.set_title(r"$\theta = 0^\circ$")
    fig.savefig(io.BytesIO(), format="png", dpi=40)
    fig.clear()


def _can_fork() -> bool:
    import os
    import threading

    return hasattr(os, "fork") and threading.active_count() == 1


def _fork_drawing(result: FoldResult, makers: dict, paths: dict) -> int | None:
    """Draw ``makers``' figures in a forked child; its process id (``None`` if it could not start)."""
    import os

    try:
        pid = os.fork()
    except OSError:
        return None
    if pid:
        return pid
    code = 1
    try:  # the child: draw, write (atomically) and leave without running the parent's exit handlers
        for name, make in makers.items():
            save_figure(make(result), paths[name])
        code = 0
    finally:
        os._exit(code)
