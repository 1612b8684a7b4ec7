"""Figures of a ring's states: the gallery, the energy levels with barriers, the atlas.

Contract: read a :class:`~ringfold.states.StateCatalog` or an atlas (the per-curvature
catalogs of :mod:`ringfold.states.atlas`) and draw; nothing here solves. Shapes are drawn
in their own plane (:func:`ringfold.plotting.study.folded_outline`), in units of ``R0``;
stable states solid, unstable dashed, undecided dotted, in the style of a journal's
stability map. Data artists carry a ``gid``: ``"state-<k>"`` (gallery panels),
``"level-<k>"`` and ``"barrier"`` (levels), ``"branch-<k>"`` and ``"fold"`` (atlas).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..states.state import Stability
from .study import folded_outline
from .style import ENERGY_LABEL, LABELS, MOMENT_LABEL, PAGE_WIDTH, THETA_LABEL, design_title, new_figure

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

    from ..states import StateCatalog

__all__ = ["STABILITY_STYLES", "plot_atlas", "plot_bifurcation_diagram", "plot_levels", "plot_state_gallery"]

#: Line style of each stability (journal convention: stable solid, unstable dashed).
STABILITY_STYLES = {Stability.STABLE: "-", Stability.UNSTABLE: "--", Stability.UNDECIDED: ":"}
_STABILITY_COLOURS = {Stability.STABLE: "C0", Stability.UNSTABLE: "C3", Stability.UNDECIDED: "0.4"}


def plot_state_gallery(catalog: StateCatalog, *, columns: int | None = None) -> Figure:
    """Every state's shape in its own plane, one panel each, by increasing energy.

    Each panel is titled with its index, loop count, stability and energy ``U_bar``; the
    figure with the ring and what the search covered.
    """
    states = catalog.states
    if not states:
        raise ValueError(f"the catalog of {catalog.ring.description} has no state to draw")
    columns = columns or min(len(states), 5)
    rows = math.ceil(len(states) / columns)
    fig = new_figure((min(PAGE_WIDTH, 1.6 * columns + 0.4), 1.75 * rows + 0.5))
    axes = np.atleast_1d(fig.subplots(rows, columns)).ravel()
    half = 0.0
    outlines = [folded_outline(s.configuration, 0) for s in states]
    for q in outlines:
        half = max(half, float(np.max(np.abs(q))))
    half = 1.08 * (half or 1.0)
    for k, (ax, state, q) in enumerate(zip(axes, states, outlines)):
        ax.plot(q[:, 0], q[:, 1], ls=STABILITY_STYLES[state.stability], color=_STABILITY_COLOURS[state.stability],
                lw=1.2, gid=f"state-{k}")
        ax.set_xlim(-half, half)
        ax.set_ylim(-half, half)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        shape = "non-planar" if state.loops is None else f"{state.loops} loop" + ("" if state.loops == 1 else "s")
        ax.set_title(f"{k}: {shape}, {state.stability.value}\n" rf"$\bar U$ = {state.energy_bar:.3f}",
                     fontsize="x-small")
    for ax in axes[len(states):]:
        ax.set_axis_off()
    fig.suptitle(design_title(ring=catalog.ring, section=catalog.section,
                              heading=rf"states (each in its own plane; half width ${half:.2f}\,R_0$)", wrap=True),
                 fontsize="small")
    return fig


def plot_levels(catalog: StateCatalog) -> Figure:
    """The states' energies as levels, with the barriers between neighbours as arrows.

    Levels are grouped by loop count along the horizontal axis; a barrier from state ``a``
    to ``b`` is drawn from ``a``'s level up to the peak energy.
    """
    fig = new_figure((PAGE_WIDTH / 2, 3.0))
    ax = fig.add_subplot()
    def group(s):
        return -1 if s.loops is None else s.loops

    loops = sorted({group(s) for s in catalog.states})
    column = {n: i for i, n in enumerate(loops)}
    xs = {}
    for k, s in enumerate(catalog.states):
        x = column[group(s)] + 0.12 * (sum(1 for j in range(k) if group(catalog.states[j]) == group(s)) % 4)
        xs[k] = x
        ax.hlines(s.energy_bar, x - 0.1, x + 0.1, colors=_STABILITY_COLOURS[s.stability],
                  linestyles=STABILITY_STYLES[s.stability], lw=2, gid=f"level-{k}")
        ax.annotate(str(k), (x + 0.11, s.energy_bar), fontsize="x-small", va="center")
    for b in catalog.barriers:
        if b.height <= 0:
            continue
        x = xs[b.start]
        ax.annotate("", xy=(x, b.peak), xytext=(x, catalog.states[b.start].energy_bar),
                    arrowprops=dict(arrowstyle="->", color="0.5", lw=0.7), gid="barrier")
    ax.set_xticks(range(len(loops)), ["non-planar" if n < 0 else f"{n} loop{'s' if n != 1 else ''}" for n in loops])
    ax.set_ylabel(ENERGY_LABEL)
    ax.set_title(design_title(ring=catalog.ring, section=catalog.section, wrap=True), fontsize="small")
    return fig


def _family_label(family) -> str:
    loops = family.loops
    shape = "non-planar" if loops is None else f"{loops} loop" + ("" if loops == 1 else "s")
    return f"{family.id}: {shape}"


def _draw_families(ax, atlas, quantity: str, limit: float) -> list[int]:
    """One curve per family (solid where stable, dashed where not); returns the hidden ones."""
    hidden = []
    for family in atlas.families:
        c = np.array([m.curvature for m in family.members])
        y = np.array([m.value(quantity) for m in family.members], dtype=float)
        if not np.isfinite(y).any() or np.nanmin(y) > limit:
            hidden.append(family.id)
            continue
        colour = f"C{family.id % 10}"
        for stability, style in STABILITY_STYLES.items():
            flag = np.array([m.stability is stability for m in family.members])
            if not flag.any():
                continue
            # each stretch keeps the next point, so that solid and dashed stretches meet
            show = flag | (np.roll(flag, 1) & (np.arange(len(flag)) > 0))
            ax.plot(c, np.where(show, y, np.nan), ls=style, color=colour, lw=1.2, gid=f"branch-{family.id}")
        for end in family.ends:
            ax.plot([end.curvature], [end.value(quantity)], "x", color=colour, ms=6, gid="fold")
    return hidden


def plot_atlas(atlas, *, energy_window: float = 1.6) -> Figure:
    """The states against the side curvature ``c``, in the style of a stability map.

    Top: the energy of every state family, stable stretches solid, unstable dashed (and
    undecided dotted), the ends of a family inside the range (a fold in ``c``: a state
    appears or disappears) marked with crosses; the axis stops at ``energy_window`` times
    the highest energy of the families stable over at least a quarter of their members
    (those above are named in the title). Middle: the packing ratio of the planar
    states. Bottom: the number of stable states at each ``c``.
    """
    from matplotlib.lines import Line2D

    fig = new_figure((PAGE_WIDTH, 5.2))
    ax, ax_pack, ax_count = fig.subplots(3, 1, sharex=True, height_ratios=(3, 2, 1))
    mostly_stable = [f for f in atlas.families
                     if sum(m.stability is Stability.STABLE for m in f.members) >= 0.25 * len(f.members)]
    top = max((m.energy_bar for f in mostly_stable for m in f.members), default=1.0)
    limit = energy_window * max(top, 1e-9)
    hidden = _draw_families(ax, atlas, "energy_bar", limit)
    ax.set_ylim(-0.03 * limit, limit)
    ax.set_ylabel(ENERGY_LABEL)
    _draw_families(ax_pack, atlas, "packing_ratio", math.inf)
    ax_pack.set_ylabel(LABELS["packing_ratio"])
    packing = [m.packing_ratio for f in atlas.families for m in f.members if math.isfinite(m.packing_ratio)]
    ax_pack.set_ylim(0.0, 1.05 * max(packing + [1.0]))
    title = atlas.title + (f"\n(families {', '.join(map(str, hidden))} lie above the energy frame)" if hidden else "")
    ax.set_title(title, fontsize="small")
    handles = [Line2D([], [], color=f"C{f.id % 10}", lw=1.5) for f in atlas.families]
    handles += [Line2D([], [], color="0.3", ls=STABILITY_STYLES[k]) for k in (Stability.STABLE, Stability.UNSTABLE)]
    labels = [_family_label(f) for f in atlas.families] + ["stable", "unstable"]
    ax.legend(handles, labels, fontsize="x-small", frameon=False, loc="upper left", ncols=3)
    counts = atlas.stable_counts()
    if counts:
        ax_count.step([cc for cc, _ in counts], [n for _, n in counts], where="mid", color="0.2", lw=1.0,
                      gid="stable-count")
        ax_count.set_ylim(0, max(n for _, n in counts) + 1)
    ax_count.set_ylabel("stable")
    ax_count.set_xlabel(LABELS["curvature"])
    return fig


def plot_bifurcation_diagram(diagram, *, title: str = "", ax=None) -> Figure:
    """The moment ``M_bar`` against ``theta`` on every branch of a bifurcation diagram.

    The folding path solid, switched branches dashed; folds marked with triangles, branch
    points with circles, unloaded states (``M_bar = 0``) on the zero line.
    """
    owned = ax is None
    if owned:
        fig = new_figure((PAGE_WIDTH / 2, 3.0))
        ax = fig.add_subplot()
    for b in diagram.branches:
        p = b.path
        ax.plot(p.lam, p.observables[:, 0], ls="-" if b.origin is None else "--", color=f"C{b.id % 10}", lw=1.1,
                gid=f"branch-{b.id}", label="folding path" if b.origin is None else f"branch {b.id}")
        for point in b.folds:
            m = float(np.interp(point.s, p.s, p.observables[:, 0]))
            ax.plot([point.lam], [m], "v", color=f"C{b.id % 10}", ms=5, gid="fold")
    for node in diagram.branch_points:
        b = diagram.branches[node.branches[0]] if node.branches else None
        if b is not None:
            m = float(np.interp(node.lam, *_monotone(b.path.lam, b.path.observables[:, 0])))
            ax.plot([node.lam], [m], "o", mfc="none", color="k", ms=6, gid="branch-point")
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.set_xlabel(THETA_LABEL)
    ax.set_ylabel(MOMENT_LABEL)
    if title:
        ax.set_title(title, fontsize="small")
    ax.legend(fontsize="x-small", frameon=False)
    return ax.figure if owned else ax


def _monotone(x: np.ndarray, y: np.ndarray):
    """``(x, y)`` sorted by ``x`` (for interpolating a branch point's moment near its branch)."""
    order = np.argsort(x)
    return x[order], y[order]
