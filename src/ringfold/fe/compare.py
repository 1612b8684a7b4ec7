"""Compare folds of one ring by different models (rod, full-ring, finite elements).

Contract: pure functions of stored :class:`~ringfold.results.FoldResult` objects.
:func:`compare` summarizes each (:func:`ringfold.analysis.summarize`) and tabulates the
SPEC 4 answers side by side with their differences from a reference model (the rod
model by default); :func:`format_comparison` renders the table as text;
:func:`plot_comparison` overlays the moment and energy curves with
:func:`ringfold.plotting.plot_moment` / :func:`~ringfold.plotting.plot_energy` and draws
the folded shapes. Nothing here solves a fold.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..analysis import FoldSummary, summarize
from ..results import FoldResult

__all__ = ["Comparison", "ComparisonRow", "compare", "format_comparison", "plot_comparison"]


@dataclass(frozen=True)
class ComparisonRow:
    """One quantity for every model, and its differences from the reference model.

    ``values`` are in the order of :attr:`Comparison.models`; ``difference`` and
    ``relative`` are ``value - reference`` and ``value / reference - 1`` (None for
    categorical quantities and for the reference itself).
    """

    name: str
    unit: str
    values: tuple
    difference: tuple
    relative: tuple


@dataclass(frozen=True)
class Comparison:
    """The comparison table of several folds of the same ring."""

    description: str
    models: tuple[str, ...]
    reference: str
    rows: tuple[ComparisonRow, ...]
    summaries: dict
    notes: tuple[str, ...] = ()

    def row(self, name: str) -> ComparisonRow:
        for r in self.rows:
            if r.name == name:
                return r
        raise KeyError(f"no row {name!r}; rows: {[r.name for r in self.rows]}")

    def to_dict(self) -> dict:
        """JSON-ready: ``{"models", "reference", "rows": {name: {"values": {model: value}, ...}}}``
        (NaN becomes None)."""
        rows = {}
        for r in self.rows:
            rows[r.name] = {"unit": r.unit, "values": dict(zip(self.models, map(_plain, r.values))),
                            "difference": dict(zip(self.models, map(_plain, r.difference))),
                            "relative": dict(zip(self.models, map(_plain, r.relative)))}
        return {"description": self.description, "models": list(self.models), "reference": self.reference,
                "rows": rows, "notes": list(self.notes)}


def _plain(value):
    """A JSON-ready Python value (numpy scalars unwrapped, NaN and infinities as None)."""
    if hasattr(value, "item"):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


#: (row name, unit, getter from the summary, numeric)
_QUANTITIES = (
    ("peak moment", "M_bar", lambda s: s.peak_moment, True),
    ("theta at peak", "rad", lambda s: s.theta_at_peak, True),
    ("energy at pi", "U_bar", lambda s: s.energy_at_pi, True),
    ("zero crossing", "rad", lambda s: s.zero_crossings[0] if s.zero_crossings else math.nan, True),
    ("packing ratio", "%", lambda s: 100.0 * s.packing_ratio, True),
    ("loops", "", lambda s: s.loops, False),
    ("classification", "", lambda s: s.state.value, False),
    ("straight sides", "", lambda s: s.straight_sides, False),
    ("fold time", "s", lambda s: s.wall_seconds, False),
)


def compare(results: dict[str, FoldResult], reference: str | None = None, notes: tuple[str, ...] = ()) -> Comparison:
    """Tabulate the SPEC 4 answers of several folds of one ring.

    Parameters
    ----------
    results
        ``{model label: result}``, e.g. ``{"rod": ..., "fe": ...}`` (insertion order kept).
    reference
        Label of the model the differences are taken from (default: the first).
    notes
        Remarks carried into the table (e.g. a model that was skipped and why).
    """
    if not results:
        raise ValueError("compare needs at least one fold result")
    models = tuple(results)
    reference = models[0] if reference is None else reference
    if reference not in results:
        raise ValueError(f"reference {reference!r} is not among the models {list(models)}")
    summaries: dict[str, FoldSummary] = {m: summarize(r) for m, r in results.items()}
    rows = []
    for name, unit, get, numeric in _QUANTITIES:
        values = tuple(get(summaries[m]) for m in models)
        ref = get(summaries[reference])
        if numeric:
            diff = tuple(None if m == reference else v - ref for m, v in zip(models, values))
            rel = tuple(None if m == reference or not ref else v / ref - 1.0 for m, v in zip(models, values))
        else:
            diff = rel = tuple(None for _ in models)
        rows.append(ComparisonRow(name, unit, values, diff, rel))
    description = results[reference].ring.description
    return Comparison(description, models, reference, tuple(rows), summaries, tuple(notes))


def _fmt(value) -> str:
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return "nan" if not math.isfinite(value) else f"{value:.4f}"
    return str(value)


def format_comparison(comparison: Comparison) -> str:
    """The table as aligned text: one row per quantity, one column per model, then the
    differences of each other model from the reference (absolute, and relative in %)."""
    c = comparison
    others = [m for m in c.models if m != c.reference]
    header = ["quantity"] + list(c.models) + [f"{m} - {c.reference}" for m in others] + \
        [f"{m} / {c.reference} - 1" for m in others]
    table = [header]
    for r in c.rows:
        name = f"{r.name} ({r.unit})" if r.unit else r.name
        cells = [name] + [_fmt(v) for v in r.values]
        for m in others:
            d = r.difference[c.models.index(m)]
            cells.append("" if d is None else f"{d:+.4f}")
        for m in others:
            q = r.relative[c.models.index(m)]
            cells.append("" if q is None else f"{100.0 * q:+.2f} %")
        table.append(cells)
    widths = [max(len(row[k]) for row in table) for k in range(len(header))]
    lines = [f"ringfold compare: {c.description}"]
    for i, row in enumerate(table):
        lines.append("  " + "  ".join(cell.ljust(w) if k == 0 else cell.rjust(w)
                                      for k, (cell, w) in enumerate(zip(row, widths))))
        if i == 0:
            lines.append("  " + "  ".join("-" * w for w in widths))
    for note in c.notes:
        lines.append(f"  note: {note}")
    return "\n".join(lines)


def _folded_outline(result: FoldResult):
    """Folded centreline in its own best-fit plane, units of R0: centred on its centroid,
    turned so that loading corner A points up, mirrored so that it runs counterclockwise.
    Models may place and orient the folded ring differently in space (the full-ring model
    leaves it free); this makes their outlines comparable."""
    import numpy as np

    from .. import shape
    from ..plotting import CENTRELINE_SUBDIVISIONS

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
    import matplotlib
    import matplotlib.figure

    from ..plotting import plot_energy, plot_moment

    fig = matplotlib.figure.Figure(figsize=(10.5, 3.4), layout="constrained")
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
