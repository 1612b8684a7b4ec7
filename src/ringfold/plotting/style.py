"""The figure style every ringfold figure shares: labels, names, titles, sizes, shapes, curves.

Contract: constants and small helpers of the plotting layer only (no figure of its own).
Figures are bare :class:`matplotlib.figure.Figure` objects with constrained layout (no
pyplot registry, no global ``rcParams`` change), ``theta`` axes run from 0 with ticks
at multiples of ``pi/4``, lengths are in units of ``R0``, and every artist that carries
data has a ``gid`` so that :func:`find_artists` finds it without depending on drawing
order.

What every figure shares, and where it comes from here:

- **labels**: every axis and colour-bar label is an entry of :data:`LABELS` (mathtext),
  every model's name an entry of :data:`MODEL_LABELS`;
- **titles**: :func:`design_title` names the design that was run (ring, ``c``, ``R0``,
  ``t x h``, model), with numbers from the values actually run (:func:`format_value`);
- **2-D shapes**: :func:`plane_outline` draws a ring in its own best-fit plane, centred on
  its centroid, long axis horizontal, in units of ``R0`` (axes :data:`U_LABEL`,
  :data:`V_LABEL`); :func:`frame_shapes` frames them with equal aspect about the origin;
- **curves**: :func:`path_curve` draws ``M_bar(theta)`` and ``U_bar(theta)`` from the
  path's cubic Hermite interpolant (the path stores derivatives along its arclength),
  so a curve has no kinks between path points; :func:`curve_on_grid` samples it on a
  common ``theta`` grid (model differences).

Nothing here computes physics: the interpolants only read stored path columns.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import matplotlib.figure
import numpy as np

from .. import shape
from ..interpolation import hermite
from ..results import FoldResult, Model
from ..units import MM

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
    "INTEGER_QUANTITIES",
    "ISOMETRIC_AZIMUTH",
    "ISOMETRIC_ELEVATION",
    "LABELS",
    "MODEL_LABELS",
    "MOMENT_LABEL",
    "PAGE_WIDTH",
    "PATH_SUBDIVISIONS",
    "PLANE_NOTE",
    "SAVE_DPI",
    "THETA_LABEL",
    "U_LABEL",
    "V_LABEL",
    "angle_axis",
    "axes_or_new",
    "closed_centreline",
    "curve_on_grid",
    "design_title",
    "find_artists",
    "format_value",
    "format_values",
    "frame_shapes",
    "label",
    "model_label",
    "new_figure",
    "outline_centroid",
    "path_curve",
    "plane_outline",
    "require_path",
    "save_figure",
    "section_text",
]

#: Every axis, colour-bar and panel label of the package's figures, by quantity, in
#: mathtext (one table, so that a quantity reads the same in every figure). Design-map
#: quantities use the names of the sweep store's variables.
LABELS: dict[str, str] = {
    "theta": r"bending angle $\theta$ (rad)",
    "moment_bar": r"moment $\bar M = M R_0 / GJ$",
    "energy_bar": r"energy $\bar U = U R_0 / GJ$",
    "E1": r"$E_1 / R_0$",
    "E2": r"$E_2 / R_0$",
    "E3": r"$E_3 / R_0$",
    "u": r"in-plane $u / R_0$",
    "v": r"in-plane $v / R_0$",
    "curvature": r"side curvature $c = R_0 / R_n$",
    "curvature_fraction": r"$c$ as a fraction of the admissible range",
    "sides": r"polygon sides $n$",
    "layers": r"layers $k$",
    "corner_ratio": r"corner radius $r_c / R_0$",
    "aspect": r"aspect ratio $h / t$",
    "nu": r"Poisson's ratio $\nu$",
    "packing_ratio": "packing ratio (folded / deployed area)",
    "packing_percent": "packing ratio (%)",
    "peak_moment": r"peak moment $\bar M_\mathrm{peak}$",
    "theta_at_peak": r"$\theta$ at the peak moment (rad)",
    "energy_at_pi": r"energy $\bar U(\pi)$",
    "saddle_energy": r"saddle energy $\bar U_\mathrm{saddle}$",
    "barrier_to_fold": r"barrier to fold $\bar U_\mathrm{saddle} - \bar U(0)$",
    "barrier_to_unfold": r"barrier to unfold $\bar U_\mathrm{saddle} - \bar U(\pi)$",
    "moment_at_end": r"moment at the end $\bar M(\theta_\mathrm{end})$",
    "loops": r"loops of the folded ring",
    "side_curvature_ratio": r"folded side $|k_1| / (4\pi R_0 / L_\mathrm{ring})$",
    "turning_number": r"turning number",
    "planarity": r"planarity (RMS out-of-plane / RMS radius)",
    "state": r"classification",
    "moment_difference": r"$\Delta\bar M$",
    "energy_difference": r"$\Delta\bar U$",
}

THETA_LABEL = LABELS["theta"]
MOMENT_LABEL = LABELS["moment_bar"]
ENERGY_LABEL = LABELS["energy_bar"]
E1_LABEL = LABELS["E1"]
E2_LABEL = LABELS["E2"]
E3_LABEL = LABELS["E3"]
#: In-plane coordinates of a ring drawn in its own plane (:func:`plane_outline`).
U_LABEL = LABELS["u"]
V_LABEL = LABELS["v"]
#: One line saying how the 2-D shapes are drawn, for captions and figure notes.
PLANE_NOTE = "each ring in its own best-fit plane, centred on its centroid, long axis horizontal"

#: Quantities that take integer values only (integer ticks, cells centred on the integers).
INTEGER_QUANTITIES = frozenset({"sides", "layers", "loops"})

#: How each model is named in legends, titles and tables: the one naming table.
MODEL_LABELS = {Model.ROD: "Kirchhoff rod", Model.DER: "full-ring rod", Model.FE: "finite elements (CalculiX)"}

#: Hermite subdivisions of each node interval when drawing a centreline.
CENTRELINE_SUBDIVISIONS = 4

#: Hermite subdivisions of each path interval when drawing ``M_bar(theta)`` or ``U_bar(theta)``.
PATH_SUBDIVISIONS = 16

#: Resolution of PNG files.
SAVE_DPI = 150

#: Single-column journal figure size in inches.
COLUMN_FIGSIZE = (3.5, 2.7)

#: Journal page width (two columns) in inches.
PAGE_WIDTH = 7.2

#: Isometric view: elevation ``atan(1/sqrt(2))`` above the ``E1-E2`` plane, azimuth 45 deg.
ISOMETRIC_ELEVATION = math.degrees(math.atan(1.0 / math.sqrt(2.0)))
ISOMETRIC_AZIMUTH = 45.0

#: Ratio of the in-plane RMS spreads above which an outline has no clear long axis.
ISOTROPIC_SPREAD = 0.9

#: Margin around a framed shape, as a fraction of its half extent.
FRAME_MARGIN = 0.08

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


# --- names and numbers -------------------------------------------------------------------

def label(name: str) -> str:
    """The shared label of quantity ``name`` (:data:`LABELS`); unknown names with spaces for underscores."""
    return LABELS.get(name, name.replace("_", " "))


def model_label(model) -> str:
    """The shared name of a model (:data:`MODEL_LABELS`), from a :class:`Model` or its value."""
    try:
        return MODEL_LABELS[Model(model)]
    except ValueError:
        return str(model)


def format_value(value: float, digits: int = 4) -> str:
    """``value`` with at most ``digits`` decimals, trailing zeros dropped.

    ``-2.0943951`` reads ``-2.0944``, ``-1.8`` reads ``-1.8``, ``3.0000000000000004``
    reads ``3``: enough to tell a clamped curvature from the listed one, no noise.
    """
    x = float(value)
    if not math.isfinite(x):
        return str(x)
    if x != 0.0 and (abs(x) >= 1e6 or abs(x) < 10.0 ** -digits):
        return f"{x:.{digits}g}"
    text = f"{x:.{digits}f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def format_values(values, digits: int = 4) -> list[str]:
    """:func:`format_value` of each value, with more digits until different values read differently."""
    values = [float(v) for v in values]
    distinct = len(set(values))
    for d in range(digits, 13):
        texts = [format_value(v, d) for v in values]
        if len(set(texts)) == distinct:
            return texts
    return texts


def section_text(section) -> str:
    """``t x h`` of a section in mm (mathtext)."""
    return rf"$t \times h = {format_value(section.thickness / MM)} \times {format_value(section.height / MM)}$ mm"


def ring_name(ring) -> str:
    """The ring's family in words: ``6-gon ring``, ``2-layer 4-gon ring``, else its description."""
    sides = getattr(ring, "sides", None)
    if sides is None:
        return ring.description
    layers = int(getattr(ring, "layers", 1))
    return f"{sides}-gon ring" if layers == 1 else f"{layers}-layer {sides}-gon ring"


def design_title(result: FoldResult | None = None, *, ring=None, section=None, model=None,
                 heading: str | None = None, wrap: bool = False) -> str:
    """The title of a figure: the design that was run.

    ``ring, c, R0, t x h, model`` (for example ``6-gon ring, $c = -2.0944$, $R_0 = 200$ mm,
    $t \\times h = 0.5 \\times 2$ mm, Kirchhoff rod``), numbers from the values actually run
    (:func:`format_value`); a line ``heading`` above it when given.

    Parameters
    ----------
    result
        A stored fold: its ring, section and model, unless given separately.
    ring, section
        The ring (or a sequence of rings: what they all share is named) and section
        (either may be omitted without ``result``).
    model
        A :class:`Model`, or a sequence of models (``A, B and C``).
    heading
        A first line (a study's title, for example).
    wrap
        Break the line after ``R0`` (for figures one column wide).
    """
    ring = ring if ring is not None else (result.ring if result is not None else None)
    section = section if section is not None else (result.section if result is not None else None)
    model = model if model is not None else (result.model if result is not None else None)
    first, second = [], []
    rings = list(ring) if isinstance(ring, (list, tuple)) else ([] if ring is None else [ring])
    if rings:
        # several rings (a study): what they share
        names = {ring_name(r) for r in rings}
        if len(names) == 1:
            first.append(names.pop())
        curvatures = {getattr(r, "curvature", None) for r in rings}
        if len(curvatures) == 1 and None not in curvatures:
            first.append(rf"$c = {format_value(curvatures.pop())}$")
        sizes = {r.R0 for r in rings}
        if len(sizes) == 1:
            first.append(rf"$R_0 = {format_value(sizes.pop() / MM)}$ mm")
    if section is not None:
        second.append(section_text(section))
    if model is not None:
        models = [model] if isinstance(model, (str, Model)) else list(model)
        names = [model_label(m) for m in models]
        second.append(names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1])
    if wrap and first and second:
        line = ", ".join(first) + ",\n" + ", ".join(second)
    else:
        line = ", ".join(first + second)
    return f"{heading}\n{line}" if heading and line else (heading or line)


# --- curves from the path's interpolant ---------------------------------------------------

def path_curve(result: FoldResult, quantity: str, subdivisions: int = PATH_SUBDIVISIONS):
    """``(theta, y)`` of ``M_bar`` (``quantity="moment"``) or ``U_bar`` (``"energy"``), densified.

    Each interval between path points is drawn as ``subdivisions`` pieces of the path's
    cubic Hermite interpolant in the path arclength ``s`` (``theta(s)`` and ``y(s)`` with
    the stored derivatives ``dtheta_ds``, ``d<quantity>_ds`` as slopes), so the curve
    passes through every path point (they are samples ``k * subdivisions`` of the curve,
    before any break) and follows a fold in ``theta`` (``theta(s)`` turning back) as the
    path does. The interpolant never bridges a jump: where the arclength does not advance
    (a restarted path) the curve is broken by a NaN; where a model stores no finite
    derivative the interval is drawn straight.

    Returns
    -------
    theta, y : ndarray
        Drawn points (NaN at breaks), shape ``((len(path) - 1) * subdivisions + 1 + breaks,)``.
    """
    if quantity not in ("moment", "energy"):
        raise ValueError(f"quantity {quantity!r} is not allowed; allowed: 'moment', 'energy'")
    if subdivisions < 1:
        raise ValueError(f"subdivisions must be >= 1, got {subdivisions}")
    p = result.path
    th, y = np.asarray(p.theta, dtype=float), np.asarray(getattr(p, f"{quantity}_bar"), dtype=float)
    if len(p) < 2:
        return th.copy(), y.copy()
    dth, dy, s = (np.asarray(a, dtype=float) for a in (p.dtheta_ds, getattr(p, f"d{quantity}_ds"), p.arclength))
    u = np.arange(subdivisions) / subdivisions
    xs, ys = [], []
    for i in range(len(p) - 1):
        h = s[i + 1] - s[i]
        if not h > 0.0:  # the arclength does not advance: a jump, not one piece of the path
            xs.append([th[i], np.nan])
            ys.append([y[i], np.nan])
            continue
        slopes = (dth[i], dth[i + 1], dy[i], dy[i + 1])
        if all(math.isfinite(v) for v in slopes):
            xs.append(hermite(th[i], th[i + 1], dth[i] * h, dth[i + 1] * h, u))
            ys.append(hermite(y[i], y[i + 1], dy[i] * h, dy[i + 1] * h, u))
        else:  # no derivatives stored: the chord
            xs.append(th[i] + u * (th[i + 1] - th[i]))
            ys.append(y[i] + u * (y[i + 1] - y[i]))
    xs.append([th[-1]])
    ys.append([y[-1]])
    return np.concatenate(xs), np.concatenate(ys)


def curve_on_grid(result: FoldResult, quantity: str, theta: np.ndarray) -> np.ndarray:
    """:func:`path_curve` sampled at the bending angles ``theta`` (rad).

    NaN outside the path's range, and where the curve is not a function of ``theta``
    (angles covered more than once, on both sides of a fold in ``theta``): a difference
    between models is only defined where each has one value.
    """
    theta = np.asarray(theta, dtype=float)
    x, y = path_curve(result, quantity)
    value = np.full(theta.shape, np.nan)
    cover = np.zeros(theta.shape, dtype=int)
    finite = np.isfinite(x) & np.isfinite(y)
    # monotone runs of x: split at NaN breaks and where the direction of theta changes
    runs, start = [], 0
    for k in range(1, len(x) + 1):
        if k == len(x) or not finite[k] or not finite[k - 1]:
            if k - start >= 2 and finite[start:k].all():
                runs.append((start, k))
            start = k + (0 if k == len(x) or finite[k] else 1)
            continue
        if k - start >= 2 and (x[k] - x[k - 1]) * (x[k - 1] - x[k - 2]) < 0:
            runs.append((start, k))
            start = k - 1
    for a, b in runs:
        xr, yr = x[a:b], y[a:b]
        if xr[-1] < xr[0]:
            xr, yr = xr[::-1], yr[::-1]
        inside = (theta >= xr[0]) & (theta <= xr[-1])
        value[inside] = np.interp(theta[inside], xr, yr)
        cover += inside
    value[cover > 1] = np.nan
    return value


# --- 2-D shapes ---------------------------------------------------------------------------

def outline_centroid(closed: np.ndarray) -> np.ndarray:
    """Centroid of a closed polyline (last point = first) by arc length: edge midpoints weighted by length."""
    closed = np.asarray(closed, dtype=float)
    edges = np.diff(closed, axis=0)
    w = np.linalg.norm(edges, axis=1)
    if w.sum() <= 0.0:
        return closed.mean(axis=0)
    return (0.5 * (closed[1:] + closed[:-1]) * w[:, None]).sum(axis=0) / w.sum()


def plane_outline(result: FoldResult, index: int = -1) -> np.ndarray:
    """Closed centreline at path point ``index`` in its own best-fit plane, units of ``R0``.

    Shape ``(m + 1, 2)``, the one way every figure draws a ring in 2-D: in the plane its
    packing ratio is measured in (:func:`ringfold.shape.best_fit_plane`), origin at its
    centroid (:func:`outline_centroid`), ``u`` (horizontal) along the largest spread,
    circulating counterclockwise, and turned so that loading point ``A`` is on the
    positive side of ``u`` (or of ``v``, when ``A`` lies on the ``u`` axis's zero line);
    shapes without a clear long axis (RMS spreads within :data:`ISOTROPIC_SPREAD`) are
    turned so that ``A`` lies on the positive ``u`` axis. Two models that reach the same
    shape in different places of space then draw on top of each other, and the deployed
    and the folded ring of one fold share the orientation of their ``A-B`` axis.
    """
    index = index % len(result.path)
    pts = closed_centreline(result, index)[:-1]
    origin, _, basis = shape.best_fit_plane(pts)
    uv = (pts - origin) @ basis.T
    uv = uv - outline_centroid(np.vstack([uv, uv[:1]]))
    a = uv[0]
    scale = float(np.max(np.abs(uv))) or 1.0
    spread = np.sqrt(np.mean(uv**2, axis=0))
    if spread[1] > ISOTROPIC_SPREAD * spread[0] and np.hypot(*a) > 1e-3 * scale:
        # no clear long axis (e.g. a star with 6-fold symmetry): put A on the +u axis
        c, s_ = a / np.hypot(*a)
        uv = uv @ np.array([[c, -s_], [s_, c]])
    elif (a[0] < 0) if abs(a[0]) > 1e-6 * scale else (a[1] < 0):
        uv = -uv  # a half-turn in the plane keeps the sense of circulation
    return np.vstack([uv, uv[:1]])


def frame_shapes(ax: Axes, outlines, *, half: float | None = None, labels: bool = True) -> float:
    """Frame outlines centred on the origin: equal aspect, the same half width on both axes.

    ``half`` (units of ``R0``) defaults to the largest coordinate of ``outlines`` plus
    :data:`FRAME_MARGIN`; returns the half width used. Axis labels are :data:`U_LABEL`
    and :data:`V_LABEL` unless ``labels`` is False.
    """
    if half is None:
        extent = max((float(np.nanmax(np.abs(q))) for q in outlines if np.size(q)), default=1.0)
        half = (1.0 + FRAME_MARGIN) * (extent or 1.0)
    ax.set_aspect("equal")
    ax.set_xlim(-half, half)
    ax.set_ylim(-half, half)
    if labels:
        ax.set_xlabel(U_LABEL)
        ax.set_ylabel(V_LABEL)
    return half
