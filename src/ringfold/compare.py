"""Compare folds of one ring by different models (rod, full ring, finite elements).

Contract: the module that joins the models. :func:`compare` summarizes stored
:class:`~ringfold.results.FoldResult` objects (:func:`ringfold.analysis.summarize`) and
tabulates the SPEC 4 answers side by side with their differences from a reference
model (the rod model by default); :func:`format_comparison` renders the table as text.
The figure that overlays the models is :func:`ringfold.plotting.compare.plot_comparison`.
Nothing here solves a fold, and no model imports this module.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .analysis import FoldSummary, summarize
from .io import json_ready
from .results import FoldResult

__all__ = ["Comparison", "ComparisonRow", "compare", "format_comparison"]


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
            rows[r.name] = {"unit": r.unit, "values": dict(zip(self.models, json_ready(list(r.values)))),
                            "difference": dict(zip(self.models, json_ready(list(r.difference)))),
                            "relative": dict(zip(self.models, json_ready(list(r.relative))))}
        return {"description": self.description, "models": list(self.models), "reference": self.reference,
                "rows": rows, "notes": list(self.notes)}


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
