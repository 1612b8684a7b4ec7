"""Design maps: packing ratio, peak moment and classification over one or two parameters.

Contract: figures drawn from a stored sweep (the :class:`xarray.Dataset` of
:func:`ringfold.sweep.run_sweep` or :func:`ringfold.sweep.load_store`); nothing here folds.
Over two parameters that form a grid the quantities are heat maps (cells centred on the
designs) with the regions where the ring inverts or does not fold hatched and outlined;
over one parameter they are curves on a background coloured by the classification;
scattered designs (random samples, or grids whose axis differs per design) are drawn as
coloured markers. Designs whose fold failed or was rejected are marked with a cross.
Labels come from the shared table (:data:`ringfold.plotting.style.LABELS`); integer
quantities (polygon sides, layers, loops) get integer ticks and cells of unit width
centred on the integers; a curve is broken (NaN) where the classification changes;
the title names the designs' shared values (:func:`~ringfold.plotting.style.design_title`).

Like :mod:`ringfold.plotting`, figures are bare :class:`matplotlib.figure.Figure` objects
(no pyplot state, works headless), and every artist that carries data has a ``gid``:
``"map-<quantity>"``, ``"region-inverts"``, ``"region-unfoldable"`` (and their
``"-outline"``), ``"straight-sides"``, ``"failed"``. This
module, like every module that imports matplotlib, is part of the plotting layer.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib.figure
import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.colors import BoundaryNorm, ListedColormap
from matplotlib.patches import Patch
from matplotlib.ticker import MaxNLocator

from ..units import MM
from .style import INTEGER_QUANTITIES, format_value, label, model_label, new_figure, save_figure

__all__ = ["STATE_COLOURS", "design_map", "save_design_map"]

#: Classification -> colour (the order is the code used in the class panel).
STATE_COLOURS = {
    "foldable": "#4daf4a",
    "inverts": "#ff7f00",
    "unfoldable": "#999999",
    "unknown": "#e41a1c",   # the path stopped before pi, or no compact folded state
    "invalid": "#ffffff",   # design rejected (outside the admissible range, wrong model)
}

def _label(name: str) -> str:
    return label(name)


def _is_integer(ds, name: str) -> bool:
    """Whether the design parameter or quantity ``name`` takes integer values only."""
    return name in INTEGER_QUANTITIES


def _integer_axis(axis, values) -> None:
    """Integer ticks on ``axis`` at most at the values drawn (all of them when few)."""
    values = np.unique(np.asarray(values, dtype=float)[np.isfinite(values)]).astype(int)
    if 0 < len(values) <= 12:
        axis.set_ticks(values, [str(v) for v in values])
    else:
        axis.set_major_locator(MaxNLocator(integer=True))


def _states(ds) -> np.ndarray:
    """Classification per design, with rejected and crashed designs as 'invalid'/'unknown'."""
    state = np.array(ds["state"].values, dtype=object).astype(str)
    status = np.array(ds["status"].values, dtype=object).astype(str)
    out = np.where(status == "invalid", "invalid", state)
    out = np.where((status == "error") | (out == ""), "unknown", out)
    return out


def _select(ds, select: Mapping | None):
    if not select:
        return ds
    mask = np.ones(ds.sizes["design"], dtype=bool)
    for name, value in select.items():
        if name not in ds.coords:
            raise ValueError(f"cannot select on {name!r}; design parameters: {sorted(ds.coords)}")
        vals = ds[name].values
        if vals.dtype.kind in "fc":
            mask &= np.isclose(vals, float(value), rtol=1e-9, atol=1e-12)
        else:
            mask &= vals.astype(str) == str(value)
    if not mask.any():
        raise ValueError(f"no design matches {dict(select)}")
    return ds.isel(design=np.flatnonzero(mask))


def _check_single_valued(ds, axes: Sequence[str]) -> None:
    from ..sweep.space import DESIGN_PARAMETERS

    for name in DESIGN_PARAMETERS:
        if name in axes or name not in ds.coords:
            continue
        if name == "curvature_fraction" and "curvature" in axes or name == "curvature" and "curvature_fraction" in axes:
            continue
        values = ds[name].values
        distinct = np.unique(values[~np.isnan(values)]) if values.dtype.kind == "f" else np.unique(values)
        if len(distinct) > 1:
            raise ValueError(f"the designs also vary in {name} ({len(distinct)} values): choose one with "
                             f"select={{'{name}': ...}} (command line: --select {name}=VALUE)")


def _edges(centres: np.ndarray, integer: bool = False) -> np.ndarray:
    """Cell edges around sorted centres (midpoints; the ends mirrored); unit cells about integers."""
    if integer:
        return np.concatenate([centres - 0.5, centres[-1:] + 0.5])
    if len(centres) == 1:
        return np.array([centres[0] - 0.5, centres[0] + 0.5])
    mid = 0.5 * (centres[1:] + centres[:-1])
    return np.concatenate([[2 * centres[0] - mid[0]], mid, [2 * centres[-1] - mid[-1]]])


def _grid(ds, x: str, y: str):
    """Index arrays of a full grid over (x, y), or None if the designs are scattered.

    An integer axis (:data:`~ringfold.plotting.style.INTEGER_QUANTITIES`) runs over every
    integer between its smallest and largest value, so that its cells are centred on the
    integers with unit width; integers no design has stay empty.
    """
    xv, yv = ds[x].values.astype(float), ds[y].values.astype(float)
    ux, uy = np.unique(xv), np.unique(yv)
    if len(ux) * len(uy) != len(xv):
        return None
    ix, iy = np.searchsorted(ux, xv), np.searchsorted(uy, yv)
    if len(set(zip(ix.tolist(), iy.tolist()))) != len(xv):
        return None
    if _is_integer(ds, x):
        ux = np.arange(ux[0], ux[-1] + 1.0)
        ix = np.searchsorted(ux, xv)
    if _is_integer(ds, y):
        uy = np.arange(uy[0], uy[-1] + 1.0)
        iy = np.searchsorted(uy, yv)
    return ux, uy, ix, iy


def design_map(ds, x: str | None = None, y: str | None = None, *,
               quantities: Sequence[str] = ("packing_ratio", "peak_moment", "state"),
               select: Mapping | None = None, title: str | None = None) -> matplotlib.figure.Figure:
    """A design map of a stored sweep.

    Parameters
    ----------
    ds
        The store (one entry per design along ``design``).
    x, y
        Design parameters on the axes (default: the sweep's varied parameters; a 1-D map
        over ``curvature_fraction`` is drawn over ``curvature``). ``y=None`` with one
        varied parameter draws curves.
    quantities
        Stored variables to map, one panel each; ``"state"`` is the classification.
    select
        ``{parameter: value}`` fixing parameters that also vary (a slice of the sweep).
    """
    ds = _select(ds, select)
    varied = [v for v in str(ds.attrs.get("varied", "")).split(",") if v]
    if select:
        varied = [v for v in varied if v not in select]
    if x is None:
        if not varied:
            raise ValueError("the store does not say which parameters vary: give x (and y)")
        x = varied[0]
        if y is None and len(varied) > 1:
            y = varied[1]
        if y is None and x == "curvature_fraction":
            x = "curvature"
    for name in (x, y):
        if name is not None and name not in ds.coords:
            raise ValueError(f"{name!r} is not a design parameter of the store; allowed: "
                             f"{sorted(c for c in ds.coords if c not in ('design', 'key'))}")
    _check_single_valued(ds, [a for a in (x, y) if a])
    states = _states(ds)
    failed = np.array(ds["status"].values, dtype=object).astype(str) != "completed"
    fig = new_figure((4.2 * len(quantities), 3.6))
    axes = fig.subplots(1, len(quantities), squeeze=False)[0]
    for ax, q in zip(axes, quantities):
        if q != "state" and q not in ds:
            raise ValueError(f"{q!r} is not stored; allowed: {sorted(ds.data_vars)}")
        if y is None:
            _curve(ax, ds, x, q, states, failed)
        else:
            grid = _grid(ds, x, y)
            if grid is None:
                _scatter(ax, ds, x, y, q, states, failed)
            else:
                _heat(ax, ds, x, y, q, states, failed, grid)
    handles = [Patch(facecolor=c, edgecolor="k", label=s) for s, c in STATE_COLOURS.items() if s in set(states)]
    if failed.any():
        from matplotlib.lines import Line2D

        handles.append(Line2D([], [], color="k", marker="x", linestyle="none", label="failed / rejected"))
    fig.legend(handles=handles, loc="outside lower center", ncols=len(handles), frameon=False)
    if title is None:
        title = _title(ds, (x, y))
    fig.suptitle(title)
    return fig


def _title(ds, axes) -> str:
    """What the designs on the map share: ring, ``R0``, ``t x h``, model (the design-title order)."""
    def single(name):
        if name in axes or name not in ds.coords:
            return None
        values = np.unique(ds[name].values)
        return values[0] if len(values) == 1 else None

    import json

    settings = json.loads(ds.attrs.get("settings", "{}") or "{}")
    parts = []
    sides, layers = single("sides"), single("layers")
    if sides is not None:
        ring = f"{int(sides)}-gon rings"
        parts.append(ring if layers in (None, 1) else f"{int(layers)}-layer {ring}")
    elif layers is not None:
        parts.append("single-layer rings" if int(layers) == 1 else f"{int(layers)}-layer rings")
    for name, text in (("corner_ratio", r"r_c / R_0"), ("nu", r"\nu")):
        value = single(name)
        if value is not None:
            parts.append(rf"${text} = {format_value(value)}$")
    if "R0" in settings:
        parts.append(rf"$R_0 = {format_value(settings['R0'] / MM)}$ mm")
    aspect = single("aspect")
    if "thickness" in settings and aspect is not None:
        t = settings["thickness"] / MM
        parts.append(rf"$t \times h = {format_value(t)} \times {format_value(t * float(aspect))}$ mm")
    model = single("model")
    if model is not None:
        parts.append(model_label(str(model)))
    return ", ".join(parts)


def _state_codes(states: np.ndarray) -> np.ndarray:
    names = list(STATE_COLOURS)
    return np.array([names.index(s) if s in names else names.index("unknown") for s in states])


def _state_cmap():
    cmap = ListedColormap(list(STATE_COLOURS.values()))
    norm = BoundaryNorm(np.arange(len(STATE_COLOURS) + 1) - 0.5, cmap.N)
    return cmap, norm


def _values(ds, q: str, states: np.ndarray) -> np.ndarray:
    v = np.array(ds[q].values, dtype=float)
    return np.where(np.isin(states, ["invalid"]), np.nan, v)


def _broken(xs: np.ndarray, v: np.ndarray, st: np.ndarray):
    """``xs, v`` with a NaN point between neighbours of different classification."""
    cut = np.flatnonzero(st[1:] != st[:-1]) + 1
    return np.insert(xs, cut, np.nan), np.insert(v, cut, np.nan)


def _curve(ax, ds, x, q, states, failed):
    xv = ds[x].values.astype(float)
    order = np.argsort(xv)
    xs, st = xv[order], states[order]
    edges = _edges(xs, integer=_is_integer(ds, x) and len(np.unique(xs)) == len(xs))
    for i, s in enumerate(st):
        ax.axvspan(edges[i], edges[i + 1], color=STATE_COLOURS.get(s, "#e41a1c"), alpha=0.25 if q != "state" else 0.9,
                   linewidth=0, gid=f"region-{s}")
    if q != "state":
        v = _values(ds, q, states)[order]
        # a change of classification is a jump, not a trend: the line is broken there
        ax.plot(*_broken(xs, v, st), "-", color="k", marker=".", markersize=3, gid=f"map-{q}")
        straight = np.asarray(ds["straight_sides"].values, dtype=bool)[order] & (st == "foldable")
        if straight.any():
            ax.plot(xs[straight], v[straight], "o", markerfacecolor="none", markeredgecolor="#377eb8",
                    markersize=6, linestyle="none", gid="straight-sides", label="straight folded sides")
            ax.legend(loc="best", fontsize="small", frameon=False)
        ax.set_ylabel(_label(q))
        if _is_integer(ds, q):
            _integer_axis(ax.yaxis, v)
            finite = v[np.isfinite(v)]
            if finite.size:
                ax.set_ylim(finite.min() - 0.5, finite.max() + 0.5)
        fx = failed[order]
        if fx.any():
            ax.plot(xs[fx], np.where(np.isfinite(v[fx]), v[fx], np.nanmin(v) if np.isfinite(v).any() else 0.0),
                    "x", color="k", gid="failed")
    else:
        ax.set_yticks([])
        fx = failed[order]
        if fx.any():
            ax.plot(xs[fx], np.full(fx.sum(), 0.5), "x", color="k", gid="failed", transform=ax.get_xaxis_transform())
    ax.set_xlim(edges[0], edges[-1])
    if _is_integer(ds, x):
        _integer_axis(ax.xaxis, xs)
    ax.set_xlabel(_label(x))
    ax.set_title(_label(q))


def _heat(ax, ds, x, y, q, states, failed, grid):
    ux, uy, ix, iy = grid
    ex, ey = _edges(ux, _is_integer(ds, x)), _edges(uy, _is_integer(ds, y))
    codes = np.full((len(uy), len(ux)), np.nan)
    codes[iy, ix] = _state_codes(states)
    if q == "state":
        cmap, norm = _state_cmap()
        ax.pcolormesh(ex, ey, codes, cmap=cmap, norm=norm, edgecolors="none", gid="map-state")
    else:
        z = np.full((len(uy), len(ux)), np.nan)
        z[iy, ix] = _values(ds, q, states)
        mesh = ax.pcolormesh(ex, ey, np.ma.masked_invalid(z), cmap="viridis", shading="flat", gid=f"map-{q}")
        bar = ax.figure.colorbar(mesh, ax=ax, label=_label(q))
        if _is_integer(ds, q):
            _integer_axis(bar.ax.yaxis, z.ravel())
        names = list(STATE_COLOURS)
        for s, hatch in (("inverts", "//"), ("unfoldable", "\\\\")):
            mask = (codes == names.index(s)).astype(float)
            if mask.any():
                # hatch the cells of this class and outline the region (cell-exact, not smoothed)
                ax.pcolor(ex, ey, np.ma.masked_where(mask == 0, mask), hatch=hatch, facecolor="none",
                          edgecolor=STATE_COLOURS[s], linewidth=0.0, gid=f"region-{s}")
                ax.add_collection(LineCollection(_cell_boundaries(ex, ey, mask > 0), colors=STATE_COLOURS[s],
                                                 linewidths=1.5, gid=f"region-{s}-outline"))
    fx = failed
    if fx.any():
        ax.plot(ux[ix[fx]], uy[iy[fx]], "x", color="k", gid="failed")
    _label_axes(ax, ds, x, y)
    ax.set_title(_label(q))


def _label_axes(ax, ds, x: str, y: str) -> None:
    """Shared labels on both axes, integer ticks at the designs' values on integer axes."""
    for name, axis in ((x, ax.xaxis), (y, ax.yaxis)):
        if _is_integer(ds, name):
            _integer_axis(axis, ds[name].values)
    ax.set_xlabel(_label(x))
    ax.set_ylabel(_label(y))


def _cell_boundaries(ex: np.ndarray, ey: np.ndarray, mask: np.ndarray) -> list:
    """Edges of the cells of ``mask`` (rows along y) that border a cell outside it or the grid."""
    padded = np.pad(mask, 1, constant_values=False)
    segments = []
    rows, cols = mask.shape
    for i in range(rows):
        for j in range(cols + 1):  # vertical edges x = ex[j]
            if padded[i + 1, j] != padded[i + 1, j + 1]:
                segments.append([(ex[j], ey[i]), (ex[j], ey[i + 1])])
    for i in range(rows + 1):      # horizontal edges y = ey[i]
        for j in range(cols):
            if padded[i, j + 1] != padded[i + 1, j + 1]:
                segments.append([(ex[j], ey[i]), (ex[j + 1], ey[i])])
    return segments


def _scatter(ax, ds, x, y, q, states, failed):
    xv, yv = ds[x].values.astype(float), ds[y].values.astype(float)
    if q == "state":
        cmap, norm = _state_cmap()
        ax.scatter(xv, yv, c=_state_codes(states), cmap=cmap, norm=norm, s=30, marker="s", edgecolors="k",
                   linewidths=0.3, gid="map-state")
    else:
        v = _values(ds, q, states)
        ok = np.isfinite(v)
        sc = ax.scatter(xv[ok], yv[ok], c=v[ok], cmap="viridis", s=30, marker="s", gid=f"map-{q}")
        bar = ax.figure.colorbar(sc, ax=ax, label=_label(q))
        if _is_integer(ds, q):
            _integer_axis(bar.ax.yaxis, v[ok])
        for s in ("inverts", "unfoldable"):
            m = states == s
            if m.any():
                ax.scatter(xv[m], yv[m], s=60, marker="o", facecolors="none", edgecolors=STATE_COLOURS[s],
                           linewidths=1.2, gid=f"region-{s}")
    if failed.any():
        ax.plot(xv[failed], yv[failed], "x", color="k", gid="failed")
    _label_axes(ax, ds, x, y)
    ax.set_title(_label(q))


def save_design_map(ds, path: str | Path, x: str | None = None, y: str | None = None, *,
                    quantities: Sequence[str] = ("packing_ratio", "peak_moment", "state"),
                    select: Mapping | None = None, dpi: int = 150) -> Path:
    """Draw :func:`design_map` and write it to ``path`` (format from the suffix)."""
    fig = design_map(ds, x, y, quantities=quantities, select=select)
    return save_figure(fig, path, dpi=dpi)

