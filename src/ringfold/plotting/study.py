"""Figures of a whole study: shape grid, overlaid curves, packing ratio, snapshots, animations.

Contract: every function reads a :class:`~ringfold.studies.StudyRun` (or one stored
:class:`~ringfold.results.FoldResult`) that was already computed, and the interpretation
of :mod:`ringfold.analysis`; nothing here folds a ring. Figures are bare
:class:`matplotlib.figure.Figure` objects (no pyplot state, no backend switch), sized
for a journal page (7.2 in wide, two columns), in the conventions of
:mod:`ringfold.plotting`: ``theta`` in rad, ``M_bar = M R0 / GJ`` at a loading point,
``U_bar = U R0 / GJ`` for the whole ring, lengths in units of ``R0``, curves from the
path's Hermite interpolant, 2-D shapes each in its own plane, centred, long axis
horizontal (:func:`~ringfold.plotting.style.plane_outline`). Panels are named by the
values actually run (``c = -2.0944`` where the study lists ``-2.1`` and the package
clamps it), figures titled with the study and what its designs share
(:func:`~ringfold.plotting.style.design_title`).

Styling that carries meaning: each case (ring) has one colour throughout a study's
figures; the model is the line style (rod solid, full-ring dashed), so where both
models apply their curves overlay (a study with one model draws solid lines). Data artists carry a ``gid`` so tests and callers
find them with :func:`ringfold.plotting.find_artists`:
``"moment-<model>"``, ``"energy-<model>"``, ``"deployed"``, ``"folded-<model>"``,
``"packing-<model>"``, ``"reported"`` (source-study values) and ``"frame-ring"``,
``"frame-marker"`` in animations.

What this module does not do: it does not change global matplotlib state, does not
compute folds, and does not write reports (:mod:`ringfold.report` does).
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib.figure
import numpy as np
from matplotlib import animation
from mpl_toolkits.mplot3d import Axes3D  # noqa: F401  (registers the "3d" projection)

from .. import analysis
from ..files import atomic_path
from ..results import FoldResult, Model
from .fold import _scale_bar, plot_snapshots
from .style import (DEPLOYED_COLOUR, ENERGY_LABEL, ISOMETRIC_AZIMUTH, ISOMETRIC_ELEVATION, ISOTROPIC_SPREAD,
                    LABELS, MODEL_LABELS, MOMENT_LABEL, PAGE_WIDTH, U_LABEL, V_LABEL, angle_axis, design_title,
                    format_values, frame_shapes, new_figure, path_curve, plane_outline)

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ..studies import StudyCase, StudyRun

__all__ = [
    "MODEL_LINESTYLES",
    "PACKING_LABEL",
    "animate_fold",
    "case_colours",
    "case_titles",
    "centred_points",
    "folded_outline",
    "plot_curves",
    "plot_moment_energy",
    "plot_packing",
    "plot_shape_grid",
    "plot_snapshot_grid",
    "primary_model",
]

#: Line style of each model (rod solid, full-ring dashed).
MODEL_LINESTYLES = {Model.ROD: "-", Model.DER: "--", Model.FE: ":"}

PACKING_LABEL = LABELS["packing_percent"]
CURVATURE_LABEL = LABELS["curvature"]

__all__ += ["ISOTROPIC_SPREAD"]  # re-exported from the style (it was defined here)


_SHAPES: dict[int, analysis.FoldedShape] = {}
_SUMMARIES: dict[int, analysis.FoldSummary] = {}


def _folded_shape(result: FoldResult) -> analysis.FoldedShape:
    """:func:`ringfold.analysis.folded_shape` at the end of the path, computed once per result.

    Several figures of a study ask for the same folded shapes (the self-contact search
    and the filled area take ~0.1-0.5 s each); the memo is keyed by the result object and
    dropped with it.
    """
    key = id(result)
    if key not in _SHAPES:
        _SHAPES[key] = analysis.folded_shape(result)
        weakref.finalize(result, _SHAPES.pop, key, None)
    return _SHAPES[key]


def _summary(result: FoldResult) -> analysis.FoldSummary:
    """:func:`ringfold.analysis.summarize`, computed once per result (for the classification)."""
    key = id(result)
    if key not in _SUMMARIES:
        _SUMMARIES[key] = analysis.summarize(result)
        weakref.finalize(result, _SUMMARIES.pop, key, None)
    return _SUMMARIES[key]


def case_titles(run: StudyRun) -> dict[str, str]:
    """Panel and legend name of every case, from the values actually run.

    Cases with a side curvature read ``$c = -2.0944$`` (the curvature run, with enough
    digits to tell the cases apart: :func:`~ringfold.plotting.style.format_values`), not
    the listed ``c = -2.1`` a clamped case is labelled with; other cases keep their label.
    """
    cases = list(run.study.cases)
    with_c = [c for c in cases if c.curvature is not None]
    texts = dict(zip([c.label for c in with_c], format_values([c.curvature for c in with_c])))
    return {c.label: (rf"$c = {texts[c.label]}$" if c.label in texts else c.label) for c in cases}


def _study_title(run: StudyRun, what: str = "", *, wrap: bool = False) -> str:
    """The study's title (and ``what`` the figure shows) over what its designs share."""
    study = run.study
    return design_title(ring=[c.ring for c in study.cases], section=study.section, model=study.models,
                        heading=study.title + (f": {what}" if what else ""), wrap=wrap)


def case_colours(n: int) -> list:
    """``n`` distinguishable colours, ordered (cases are ordered by curvature)."""
    if n <= 10:
        return [f"C{k}" for k in range(n)]
    from matplotlib import colormaps

    cmap = colormaps["viridis"]
    return [cmap(x) for x in np.linspace(0.0, 0.9, n)]


def primary_model(case: StudyCase) -> Model:
    """The model whose fold is drawn where only one is shown: the rod where it applies."""
    return Model.ROD if Model.ROD in case.models else case.models[0]


def centred_points(result: FoldResult, index: int) -> np.ndarray:
    """Configuration nodes at path point ``index`` in units of ``R0``, centred, shape (n, 3).

    Centred on the centreline's centroid (edge midpoints weighted by edge length, so
    independent of the mesh). The models fix rigid translation differently (the rod
    model by symmetry about the origin, the full-ring model by holding one node), so
    views that compare them or follow a fold use this.
    """
    pts = result.points[index] / result.ring.R0
    nxt = np.roll(pts, -1, axis=0)
    w = np.linalg.norm(nxt - pts, axis=1)
    centre = (0.5 * (pts + nxt) * w[:, None]).sum(axis=0) / w.sum() if w.sum() > 0 else pts.mean(axis=0)
    return pts - centre


def folded_outline(result: FoldResult, index: int = -1) -> np.ndarray:
    """Closed centreline at path point ``index`` in its own best-fit plane, units of ``R0``.

    Shape (m+1, 2): :func:`ringfold.plotting.style.plane_outline` (centred on its
    centroid, long axis along ``u``, loading point ``A`` on the positive side), the one
    way every figure of the package draws a ring in 2-D; kept here under its old name.
    """
    return plane_outline(result, index)


def _linestyles(run: StudyRun) -> dict[Model, str]:
    """Line style per model: :data:`MODEL_LINESTYLES` when a study compares models, else solid."""
    if len(run.study.models) > 1:
        return dict(MODEL_LINESTYLES)
    return {m: "-" for m in MODEL_LINESTYLES}


def _available(run: StudyRun):
    """``(case, colour, {model: result})`` for every case with at least one result."""
    colours = case_colours(len(run.study.cases))
    for case, colour in zip(run.study.cases, colours):
        results = run.results(case.label)
        if results:
            yield case, colour, results


# --- curves ----------------------------------------------------------------------------

def plot_curves(run: StudyRun, quantity: str = "moment", ax: Axes | None = None):
    """``M_bar(theta)`` or ``U_bar(theta)`` of every ring of a study, models overlaid.

    One colour per case, one line style per model (:data:`MODEL_LINESTYLES`); each line's
    data are the stored path columns. The legend has one entry per case (in its colour)
    and one per model (in its style).

    Parameters
    ----------
    run
        A study run.
    quantity
        ``"moment"`` or ``"energy"``.
    ax
        Axes to draw into; a new figure when omitted.

    Returns
    -------
    matplotlib.figure.Figure or matplotlib.axes.Axes
        The new figure, or ``ax`` when one was passed.
    """
    if quantity not in ("moment", "energy"):
        raise ValueError(f"quantity {quantity!r} is not allowed; allowed: 'moment', 'energy'")
    owned = ax is None
    if owned:
        fig = new_figure((PAGE_WIDTH / 2, 2.9))
        ax = fig.add_subplot()
    right = 0.0
    models_drawn: list[Model] = []
    styles = _linestyles(run)
    titles = case_titles(run)
    for case, colour, results in _available(run):
        for k, (model, result) in enumerate(results.items()):
            theta, y = path_curve(result, quantity)
            ax.plot(theta, y, color=colour, ls=styles[model], lw=1.3 if model is Model.ROD else 1.1,
                    gid=f"{quantity}-{model.value}", label=titles[case.label] if k == 0 else "_nolegend_")
            right = max(right, float(np.nanmax(theta)))
            if model not in models_drawn:
                models_drawn.append(model)
    if quantity == "moment":
        ax.axhline(0.0, color="0.3", lw=0.5, zorder=0.5, gid="zero-line")
    angle_axis(ax, right)
    ax.set_ylabel(MOMENT_LABEL if quantity == "moment" else ENERGY_LABEL)
    handles, labels = ax.get_legend_handles_labels()
    if len(models_drawn) > 1:
        from matplotlib.lines import Line2D

        for model in models_drawn:
            handles.append(Line2D([], [], color="0.2", ls=MODEL_LINESTYLES[model]))
            labels.append(MODEL_LABELS[model])
    if handles:
        ax.legend(handles, labels, fontsize="x-small", frameon=False,
                  loc="upper right" if quantity == "moment" else "upper left", ncols=1 if len(handles) < 7 else 2)
    if owned:
        ax.figure.suptitle(_study_title(run, wrap=True), fontsize="small")
    return ax.figure if owned else ax


def plot_moment_energy(run: StudyRun) -> Figure:
    """Two panels side by side: :func:`plot_curves` for the moment (a) and energy (b)."""
    fig = new_figure((PAGE_WIDTH, 3.0))
    ax_m, ax_u = fig.subplots(1, 2)
    plot_curves(run, "moment", ax=ax_m)
    plot_curves(run, "energy", ax=ax_u)
    for ax, tag in ((ax_m, "(a)"), (ax_u, "(b)")):
        ax.set_title(tag, loc="left", fontsize="medium")
    # one legend for both panels, below them (inside a panel it hides curves)
    legend = ax_m.get_legend()
    if legend is not None:
        handles, labels = legend.legend_handles, [t.get_text() for t in legend.get_texts()]
        for ax in (ax_m, ax_u):
            ax.get_legend().remove()
        fig.legend(handles, labels, loc="outside lower center", ncols=min(len(labels), 5), fontsize="x-small",
                   frameon=False)
    fig.suptitle(_study_title(run, "moment and energy"), fontsize="medium")
    return fig


# --- shapes ----------------------------------------------------------------------------

def plot_shape_grid(run: StudyRun, *, columns: int | None = None) -> Figure:
    """Deployed (top row) and folded (bottom row) shapes of every ring, per curvature.

    Every ring in its own plane (:func:`~ringfold.plotting.style.plane_outline`: the
    plane the packing ratio is measured in, centred on its centroid, long axis
    horizontal), in units of ``R0``, equal aspect, the same limits in every panel; each
    column is named by the curvature actually run (:func:`case_titles`). Folded shapes of every model
    overlay (rod solid, full ring dashed); each folded panel is titled with the loop
    count and the packing ratio of the first model
    (:func:`ringfold.analysis.folded_shape`).

    Parameters
    ----------
    run
        A study run.
    columns
        Panels per row (default: one per case, at most 6; more cases wrap).

    Returns
    -------
    matplotlib.figure.Figure
    """
    items = list(_available(run))
    if not items:
        raise ValueError(f"study {run.study.name!r} has no completed fold to draw")
    n = len(items)
    columns = columns or min(n, 6)
    blocks = math.ceil(n / columns)
    width = min(PAGE_WIDTH, max(4.8, 1.35 * columns + 0.4))  # at least wide enough for the title
    fig = new_figure((width, 2.6 * blocks + 0.3))
    axes = fig.subplots(2 * blocks, columns, squeeze=False, sharex=True, sharey=True)
    extent = 0.0
    styles = _linestyles(run)
    titles = case_titles(run)
    for k, (case, colour, results) in enumerate(items):
        row, col = 2 * (k // columns), k % columns
        top, bottom = axes[row, col], axes[row + 1, col]
        first = next(iter(results.values()))
        deployed = plane_outline(first, 0)
        top.plot(deployed[:, 0], deployed[:, 1], color=DEPLOYED_COLOUR, lw=1.0, gid="deployed")
        extent = max(extent, float(np.max(np.abs(deployed))))
        for model, result in results.items():
            folded = folded_outline(result)
            bottom.plot(folded[:, 0], folded[:, 1], color=colour, ls=styles[model],
                        lw=1.2 if model is Model.ROD else 1.0, gid=f"folded-{model.value}",
                        label=MODEL_LABELS[model])
            extent = max(extent, float(np.max(np.abs(folded))))
        shape = _folded_shape(first)
        top.set_title(titles[case.label], fontsize="small")
        loops = f"{shape.loops} loop" + ("" if shape.loops == 1 else "s")
        bottom.set_title(f"{loops}, {100 * shape.packing_ratio:.1f} %", fontsize="x-small")
        if not first.status.ok:
            bottom.text(0.5, 0.02, f"stopped at {math.degrees(first.path.theta[-1]):.0f}°", transform=bottom.transAxes,
                        ha="center", fontsize="xx-small", color="C3")
    for ax in axes.flat:
        frame_shapes(ax, [], half=1.05 * extent, labels=False)
        ax.tick_params(labelsize="x-small")
    for k in range(n, blocks * columns):
        for r in (0, 1):
            axes[2 * (k // columns) + r, k % columns].set_axis_off()
    for b in range(blocks):
        axes[2 * b, 0].set_ylabel("deployed\n" + V_LABEL, fontsize="small")
        axes[2 * b + 1, 0].set_ylabel("folded\n" + V_LABEL, fontsize="small")
    for ax in axes[-1]:
        ax.set_xlabel(U_LABEL, fontsize="x-small")
    models = run.study.models
    if len(models) > 1:
        from matplotlib.lines import Line2D

        fig.legend([Line2D([], [], color="0.2", ls=MODEL_LINESTYLES[m]) for m in models],
                   [MODEL_LABELS[m] for m in models], loc="outside lower center", ncols=len(models),
                   fontsize="x-small", frameon=False)
    fig.suptitle(_study_title(run, "deployed and folded shapes", wrap=width < 6.5), fontsize="medium")
    return fig


# --- packing -----------------------------------------------------------------------------

def plot_packing(run: StudyRun, ax: Axes | None = None):
    """Packing ratio (percent of the deployed area) of every ring against its curvature.

    One marker series per model (rod: filled circles joined by a solid line, full ring:
    hollow squares, dashed), the line broken where the classification of the fold
    changes (a foldable ring next to one that inverts is a jump, not a trend), the loop
    count written next to each rod (or first-model) point, and the source study's
    reported 3D finite-element values (SPEC 6) as black stars. Rings without a side curvature are placed by case order instead (the x axis
    then names the cases).

    Parameters
    ----------
    run
        A study run.
    ax
        Axes to draw into; a new figure when omitted.

    Returns
    -------
    matplotlib.figure.Figure or matplotlib.axes.Axes
    """
    owned = ax is None
    if owned:
        fig = new_figure((PAGE_WIDTH / 2, 2.8))
        ax = fig.add_subplot()
    cases = list(run.study.cases)
    by_curvature = all(c.curvature is not None for c in cases)
    xs = {c.label: (c.curvature if by_curvature else float(k)) for k, c in enumerate(cases)}
    markers = {Model.ROD: dict(marker="o", ms=5), Model.DER: dict(marker="s", ms=5, mfc="none")}
    for model in run.study.models:
        pts = []
        for c in cases:
            r = run.result(c.label, model)
            if r is not None and model in c.models:
                shape = _folded_shape(r)
                pts.append((xs[c.label], 100.0 * shape.packing_ratio, shape.loops, _summary(r).state.value))
        if not pts:
            continue
        pts.sort(key=lambda t: t[0])
        x, y, loops = (np.array([t[i] for t in pts], dtype=float) for i in range(3))
        states = [t[3] for t in pts]
        colour = "C0" if model is Model.ROD else "C1"
        # a NaN between neighbours of different classification breaks the line there
        xb, yb = _broken(x, y, states)
        ax.plot(xb, yb, ls=MODEL_LINESTYLES[model], lw=0.9, color=colour, gid=f"packing-{model.value}",
                label=MODEL_LABELS[model], **markers.get(model, {}))
        if model is run.study.models[0]:
            for xi, yi, li in zip(x, y, loops):
                ax.annotate(f"{int(li)}", (xi, yi), xytext=(3, 4), textcoords="offset points", fontsize="xx-small",
                            color="0.3")
    reported = [(xs[c.label], 100.0 * float(c.reported["packing_ratio"])) for c in cases
                if "packing_ratio" in c.reported]
    if reported:
        x, y = np.array(reported).T
        ax.plot(x, y, ls="none", marker="*", ms=8, color="k", gid="reported", label="source study (3D FE)")
    if by_curvature:
        ax.set_xlabel(CURVATURE_LABEL)
    else:
        ax.set_xticks([xs[c.label] for c in cases], [c.label for c in cases], rotation=20, fontsize="x-small")
    ax.set_ylabel(PACKING_LABEL)
    ax.set_ylim(bottom=0.0)
    ax.legend(fontsize="x-small", frameon=False)
    ax.set_title("numbers: loops of the folded ring; line broken where the classification changes",
                 fontsize="xx-small", loc="right", color="0.3")
    if owned:
        ax.figure.suptitle(_study_title(run, "packing ratio", wrap=True), fontsize="small")
    return ax.figure if owned else ax


def _broken(x: np.ndarray, y: np.ndarray, states) -> tuple[np.ndarray, np.ndarray]:
    """``x, y`` with a NaN point inserted between neighbours whose ``states`` differ."""
    xs, ys = [], []
    for k in range(len(x)):
        if k and states[k] != states[k - 1]:
            xs.append(np.nan)
            ys.append(np.nan)
        xs.append(x[k])
        ys.append(y[k])
    return np.array(xs, dtype=float), np.array(ys, dtype=float)


# --- 3D snapshots ------------------------------------------------------------------------

DEFAULT_SNAPSHOT_THETAS = tuple(np.linspace(0.0, math.pi, 5))


def plot_snapshot_grid(run: StudyRun, thetas: Sequence[float] = DEFAULT_SNAPSHOT_THETAS) -> Figure:
    """Folding-path snapshots in isometric 3D: one row per ring, one column per angle.

    Each row is :func:`ringfold.plotting.plot_snapshots` of the case's primary model
    (:func:`primary_model`), its configurations centred on their centroids, drawn into a
    sub-figure titled with the case (:func:`case_titles`) and the model; the panels share
    one cube and carry a scale bar in ``R0`` instead of tick labels.
    """
    items = [(case, results[primary_model(case)] if primary_model(case) in results else next(iter(results.values())))
             for case, _, results in _available(run)]
    if not items:
        raise ValueError(f"study {run.study.name!r} has no completed fold to draw")
    # a fixed layout: constrained layout of many 3D axes costs more than drawing them
    width = min(PAGE_WIDTH, 1.45 * len(thetas) + 0.3)
    wrap = width < 6.5
    heading = 0.5 if wrap else 0.35  # inches for the figure's title, a row of its own
    fig = matplotlib.figure.Figure(figsize=(width, 1.75 * len(items) + 0.3 + heading))
    head, *subfigs = np.atleast_1d(fig.subfigures(len(items) + 1, 1,
                                                  height_ratios=[heading] + [1.75 + 0.3 / len(items)] * len(items)))
    head.suptitle(_study_title(run, "folding snapshots", wrap=wrap), fontsize="small", y=0.95, va="top")
    titles = case_titles(run)
    for sub, (case, result) in zip(subfigs, items):
        plot_snapshots(result, thetas=[t for t in thetas if t <= result.path.theta.max() + 1e-9] or [0.0], fig=sub,
                       scale_bar=True)
        sub.subplots_adjust(left=0.01, right=0.99, bottom=0.02, top=0.8, wspace=0.05)
        sub.suptitle(f"{titles[case.label]} ({MODEL_LABELS[result.model]})", fontsize="small")
        for ax in sub.axes:
            ax.title.set_fontsize("x-small")
            # a grid of small panels: the scale bar carries the scale
            ax.set_xticklabels([])
            ax.set_yticklabels([])
            ax.set_zticklabels([])
            ax.set_xlabel("")
            ax.set_ylabel("")
            ax.set_zlabel("")
    return fig


# --- animation ---------------------------------------------------------------------------

class _BlittingGifWriter(animation.AbstractMovieWriter):
    """A matplotlib movie writer for GIFs that draws the still parts of a figure once.

    Built on :class:`matplotlib.animation.AbstractMovieWriter` (matplotlib's extension
    point for writers) and Pillow, like :class:`~matplotlib.animation.PillowWriter`, but
    :meth:`grab_frame` restores the background drawn in :meth:`setup` and draws only the
    ``animated`` artists: redrawing the axes, ticks and labels of every frame would cost
    about five times more.
    """

    def __init__(self, fps: int, animated: Sequence):
        super().__init__(fps=fps)
        self._animated = list(animated)

    def setup(self, fig, outfile, dpi=None):
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        super().setup(fig, outfile, dpi)
        fig.set_dpi(self.dpi)
        self._canvas = FigureCanvasAgg(fig)
        for artist in self._animated:
            artist.set_animated(True)  # left out of full draws
        self._canvas.draw()
        self._background = self._canvas.copy_from_bbox(fig.bbox)
        self._images = []

    def grab_frame(self, **savefig_kwargs):
        from PIL import Image

        self._canvas.restore_region(self._background)
        for artist in self._animated:
            artist.axes.draw_artist(artist)
        size = self._canvas.get_width_height()
        rgba = bytes(self._canvas.buffer_rgba())
        frame = Image.frombuffer("RGBA", size, rgba, "raw", "RGBA", 0, 1).convert("RGB")
        if not self._images:
            # one palette for the whole animation (the frames share their colours): mapping
            # to it is ~25x cheaper than an adaptive palette per frame, and the file smaller
            self._palette = frame.quantize(colors=64, method=Image.Quantize.MEDIANCUT)
        self._images.append(frame.quantize(palette=self._palette, dither=Image.Dither.NONE))

    def finish(self):
        first, *rest = self._images
        first.save(self.outfile, format="GIF", save_all=True, append_images=rest, duration=int(1000 / self.fps),
                   loop=0)


#: Size of an animation's frame in inches; at the default ``dpi`` of :func:`animate_fold`,
#: 1080 x 506 pixels, with text at the size of a printed figure's.
ANIMATION_FIGSIZE = (8.0, 3.75)


def animate_fold(result: FoldResult, path: str | Path, *, frames: int = 36, fps: int = 10, dpi: int = 135,
                 title: str | None = None) -> Path:
    """Write an animation of a fold: the ring in isometric 3D and the moment curve.

    Left: the centreline (units of ``R0``, centred by :func:`centred_points`, fixed cube
    of limits, no axes box but a scale bar in ``R0``) at each frame's path point, with
    the loading points; right: ``M_bar(theta)`` (the path's Hermite interpolant) with a
    marker moving along it. Frames are :data:`ANIMATION_FIGSIZE` at ``dpi`` (1080 pixels
    wide by default), titled with ``title`` over the design
    (:func:`~ringfold.plotting.style.design_title`). Written with matplotlib's :class:`~matplotlib.animation.PillowWriter`
    (GIF; no external encoder needed) or :class:`~matplotlib.animation.FFMpegWriter` when
    ``path`` ends in ``.mp4``.

    Parameters
    ----------
    result
        A stored fold.
    path
        Output file (``.gif`` or ``.mp4``).
    frames, fps, dpi
        Number of frames (see :func:`ringfold.analysis.frame_indices`), frame rate, resolution.
    title
        First line of the figure title (default: none; the design line is always there).

    Returns
    -------
    pathlib.Path
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"animation file {path.name!r}: allowed types are .gif and .mp4")
    indices = analysis.frame_indices(result, frames)
    pts = np.zeros_like(result.points)
    for i in indices:
        pts[i] = centred_points(result, i)
    p = result.path
    fig = matplotlib.figure.Figure(figsize=ANIMATION_FIGSIZE)
    fig.subplots_adjust(left=0.01, right=0.97, bottom=0.15, top=0.82, wspace=0.22)
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    ax = fig.add_subplot(1, 2, 2)
    half = 1.05 * float(np.max(np.abs(pts[indices])))
    for set_lim in (ax3.set_xlim, ax3.set_ylim, ax3.set_zlim):
        set_lim(-half, half)
    ax3.set_box_aspect((1.0, 1.0, 1.0), zoom=1.5)  # no axes box to leave room for
    ax3.set_proj_type("ortho")
    ax3.view_init(elev=ISOMETRIC_ELEVATION, azim=ISOMETRIC_AZIMUTH)
    # no axes box: drawing ticks and panes dominates the cost of a 3D frame
    ax3.set_axis_off()
    _scale_bar(ax3, half, fontsize="small")
    first = np.vstack([pts[0], pts[0][:1]])
    (ring_line,) = ax3.plot(first[:, 0], first[:, 1], first[:, 2], color="C0", lw=1.4, gid="frame-ring")
    n = pts.shape[1]
    (ab,) = ax3.plot(pts[0, [0, n // 2], 0], pts[0, [0, n // 2], 1], pts[0, [0, n // 2], 2], ls="none", marker="o",
                     ms=3.5, color="C3")
    ax.plot(*path_curve(result, "moment"), color="C0", lw=1.4, gid="moment")
    ax.axhline(0.0, color="0.3", lw=0.5, zorder=0.5)
    (marker,) = ax.plot([p.theta[0]], [p.moment_bar[0]], ls="none", marker="o", ms=5, color="C3",
                        gid="frame-marker")
    # the shared (mathtext) labels: the GIF writer draws the still parts once; only the
    # angle readout changes per frame, and it is plain text
    angle_axis(ax, float(np.max(p.theta)))
    ax.set_ylabel(MOMENT_LABEL)
    fig.suptitle(design_title(result, heading=title), fontsize="medium")
    label = ax3.text2D(0.02, 0.98, "", transform=ax3.transAxes, fontsize="medium", va="top")
    if suffix == ".gif":
        writer = _BlittingGifWriter(fps, [ring_line, ab, marker, label])
    else:
        writer = animation.FFMpegWriter(fps=fps, extra_args=["-f", "mp4"])  # the temporary file has no .mp4
    with atomic_path(path) as tmp, writer.saving(fig, str(tmp), dpi=dpi):
        for i in indices:
            q = np.vstack([pts[i], pts[i][:1]])
            ring_line.set_data_3d(q[:, 0], q[:, 1], q[:, 2])
            ab.set_data_3d(pts[i, [0, n // 2], 0], pts[i, [0, n // 2], 1], pts[i, [0, n // 2], 2])
            marker.set_data([p.theta[i]], [p.moment_bar[i]])
            label.set_text(f"θ = {math.degrees(p.theta[i]):.0f}°")
            writer.grab_frame()
    fig.clear()
    return path
