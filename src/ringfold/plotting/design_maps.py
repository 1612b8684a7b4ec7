"""Design maps: packing ratio, peak moment and classification over one or two parameters.

Contract: figures drawn from a stored sweep (the :class:`xarray.Dataset` of
:func:`ringfold.sweep.run_sweep` or :func:`ringfold.sweep.load_store`); nothing here folds.
Over two parameters that form a grid the quantities are heat maps (cells centred on the
designs) with the regions where the ring inverts or does not fold hatched and outlined;
over one parameter they are curves on a background coloured by the classification;
scattered designs (random samples, or grids whose axis differs per design) are drawn as
coloured markers. Designs whose fold failed or was rejected are marked with a cross.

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

from .style import new_figure, save_figure

__all__ = ["STATE_COLOURS", "design_map", "save_design_map"]

#: Classification -> colour (the order is the code used in the class panel).
STATE_COLOURS = {
    "foldable": "#4daf4a",
    "inverts": "#ff7f00",
    "unfoldable": "#999999",
    "unknown": "#e41a1c",   # the path stopped before pi, or no compact folded state
    "invalid": "#ffffff",   # design rejected (outside the admissible range, wrong model)
}

_LABELS = {
    "curvature": "side curvature c = R0/Rn",
    "curvature_fraction": "c as a fraction of the admissible range",
    "sides": "polygon n",
    "layers": "layers",
    "corner_ratio": "rc / R0",
    "aspect": "h / t",
    "nu": "Poisson's ratio",
    "packing_ratio": "packing ratio",
    "peak_moment": "peak moment M_bar",
    "energy_at_pi": "U_bar at pi",
    "energy_barrier": "energy barrier U_bar",
    "theta_at_peak": "theta at peak (rad)",
    "side_curvature_ratio": "folded side |k1| / (4 pi R0 / L)",
    "state": "classification",
}


def _label(name: str) -> str:
    return _LABELS.get(name, name)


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


def _edges(centres: np.ndarray) -> np.ndarray:
    """Cell edges around sorted centres (midpoints; the ends mirrored)."""
    if len(centres) == 1:
        return np.array([centres[0] - 0.5, centres[0] + 0.5])
    mid = 0.5 * (centres[1:] + centres[:-1])
    return np.concatenate([[2 * centres[0] - mid[0]], mid, [2 * centres[-1] - mid[-1]]])


def _grid(ds, x: str, y: str):
    """Index arrays of a full grid over (x, y), or None if the designs are scattered."""
    xv, yv = ds[x].values.astype(float), ds[y].values.astype(float)
    ux, uy = np.unique(xv), np.unique(yv)
    if len(ux) * len(uy) != len(xv):
        return None
    ix, iy = np.searchsorted(ux, xv), np.searchsorted(uy, yv)
    if len(set(zip(ix.tolist(), iy.tolist()))) != len(xv):
        return None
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
        fixed = {name: ds[name].values[0] for name in ("sides", "layers", "model") if name not in (x, y) and name in ds.coords}
        title = ", ".join(f"{k} = {v}" for k, v in fixed.items())
    fig.suptitle(title)
    return fig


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


def _curve(ax, ds, x, q, states, failed):
    xv = ds[x].values.astype(float)
    order = np.argsort(xv)
    xs, st = xv[order], states[order]
    edges = _edges(xs)
    for i, s in enumerate(st):
        ax.axvspan(edges[i], edges[i + 1], color=STATE_COLOURS.get(s, "#e41a1c"), alpha=0.25 if q != "state" else 0.9,
                   linewidth=0, gid=f"region-{s}")
    if q != "state":
        v = _values(ds, q, states)[order]
        ax.plot(xs, v, "-", color="k", marker=".", markersize=3, gid=f"map-{q}")
        straight = np.asarray(ds["straight_sides"].values, dtype=bool)[order] & (st == "foldable")
        if straight.any():
            ax.plot(xs[straight], v[straight], "o", markerfacecolor="none", markeredgecolor="#377eb8",
                    markersize=6, linestyle="none", gid="straight-sides", label="straight folded sides")
            ax.legend(loc="best", fontsize="small", frameon=False)
        ax.set_ylabel(_label(q))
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
    ax.set_xlabel(_label(x))
    ax.set_title(_label(q))


def _heat(ax, ds, x, y, q, states, failed, grid):
    ux, uy, ix, iy = grid
    ex, ey = _edges(ux), _edges(uy)
    codes = np.full((len(uy), len(ux)), np.nan)
    codes[iy, ix] = _state_codes(states)
    if q == "state":
        cmap, norm = _state_cmap()
        ax.pcolormesh(ex, ey, codes, cmap=cmap, norm=norm, edgecolors="none", gid="map-state")
    else:
        z = np.full((len(uy), len(ux)), np.nan)
        z[iy, ix] = _values(ds, q, states)
        mesh = ax.pcolormesh(ex, ey, np.ma.masked_invalid(z), cmap="viridis", shading="flat", gid=f"map-{q}")
        ax.figure.colorbar(mesh, ax=ax, label=_label(q))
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
    ax.set_xlabel(_label(x))
    ax.set_ylabel(_label(y))
    ax.set_title(_label(q))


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
        ax.figure.colorbar(sc, ax=ax, label=_label(q))
        for s in ("inverts", "unfoldable"):
            m = states == s
            if m.any():
                ax.scatter(xv[m], yv[m], s=60, marker="o", facecolors="none", edgecolors=STATE_COLOURS[s],
                           linewidths=1.2, gid=f"region-{s}")
    if failed.any():
        ax.plot(xv[failed], yv[failed], "x", color="k", gid="failed")
    ax.set_xlabel(_label(x))
    ax.set_ylabel(_label(y))
    ax.set_title(_label(q))


def save_design_map(ds, path: str | Path, x: str | None = None, y: str | None = None, *,
                    quantities: Sequence[str] = ("packing_ratio", "peak_moment", "state"),
                    select: Mapping | None = None, dpi: int = 150) -> Path:
    """Draw :func:`design_map` and write it to ``path`` (format from the suffix)."""
    fig = design_map(ds, x, y, quantities=quantities, select=select)
    return save_figure(fig, path, dpi=dpi)

