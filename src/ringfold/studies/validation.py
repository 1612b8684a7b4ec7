"""The SPEC section 6 cases and reference values, and the validation table.

Contract: run every single-layer case of the source study that the symmetric rod model
covers, and compare with (a) exact results that any correct implementation must
reproduce (circle limit, force-free folded energy) and (b) the values the source study
reports from 3D finite elements, which a rod model is not expected to match exactly.
Nothing is tuned to the reported values: they are only printed next to ours.

Where a listed curvature lies outside this package's admissible range for the chosen
size convention, the package's own limit is used and the row says so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..analysis import summarize
from ..fold import fold
from ..geometry import CircleRing, PolygonRing, SizeConvention
from .catalog import REPORTED_FE, SPEC_SINGLE_LAYER_CASES, clamp_to_admissible

__all__ = ["ValidationRow", "format_table", "validation_rows"]

@dataclass(frozen=True)
class ValidationRow:
    """One comparison: ``computed`` against ``reference`` from ``source``."""

    case: str
    quantity: str
    computed: object
    reference: object
    source: str  # "exact" or "source study (3D FE)"
    note: str = ""

    @property
    def difference(self) -> object:
        if isinstance(self.computed, bool) or isinstance(self.reference, bool):
            return "same" if self.computed == self.reference else "differs"
        if isinstance(self.computed, (int, float)) and isinstance(self.reference, (int, float)):
            return self.computed - self.reference
        return "same" if self.computed == self.reference else "differs"

    @property
    def relative_difference(self) -> float:
        d = self.difference
        if isinstance(d, float) and self.reference not in (0, 0.0) and isinstance(self.reference, (int, float)):
            return d / float(self.reference)
        return math.nan


def validation_rows(size: SizeConvention = SizeConvention.SOURCE, **fold_kwargs) -> list[ValidationRow]:
    """Fold every covered case and compare with the references (see module docstring)."""
    rows: list[ValidationRow] = []
    circle = summarize(fold(CircleRing(), **fold_kwargs))
    rows += [
        ValidationRow("circle", "packing_ratio", circle.packing_ratio, 1.0 / 9.0, "exact"),
        ValidationRow("circle", "energy_at_pi", circle.energy_at_pi, 4.0 * math.pi * circle.alpha, "exact"),
        ValidationRow("circle", "loops", circle.loops, 3, "exact"),
        ValidationRow("circle", "moment_at_pi", circle.moment_at_end, 0.0, "exact"),
    ]
    for sides, curvatures in SPEC_SINGLE_LAYER_CASES.items():
        for listed in curvatures:
            c, note = clamp_to_admissible(sides, listed, size)
            s = summarize(fold(PolygonRing(sides, c, size=size), **fold_kwargs))
            name = f"{sides}-gon c={listed:g}"
            rows.append(ValidationRow(name, "energy_at_pi", s.energy_at_pi, s.energy_at_pi_force_free, "exact", note))
            rows.append(ValidationRow(name, "moment_at_pi", s.moment_at_end, 0.0, "exact" if s.bistable else "n/a"))
            reported = REPORTED_FE.get((sides, listed), {})
            for quantity in ("packing_ratio", "loops", "straight_sides"):
                value = getattr(s, quantity)
                rows.append(ValidationRow(name, quantity, value, reported.get(quantity, "-"),
                                          "source study (3D FE)" if quantity in reported else "-"))
            rows.append(ValidationRow(name, "state", s.state.value, "-", "-"))
            rows.append(ValidationRow(name, "peak_moment", s.peak_moment, "-", "-"))
    return rows


def _fmt(v) -> str:
    if isinstance(v, bool) or isinstance(v, str) or isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.6g}"
    return str(v)


def format_table(rows: list[ValidationRow]) -> str:
    """Plain-text table: case, quantity, computed, reference, difference, source, note."""
    header = ("case", "quantity", "computed", "reference", "difference", "source", "note")
    body = [(r.case, r.quantity, _fmt(r.computed), _fmt(r.reference), _fmt(r.difference) if r.reference != "-" else "",
             r.source, r.note) for r in rows]
    widths = [max(len(h), *(len(b[i]) for b in body)) for i, h in enumerate(header)]
    line = "  ".join(h.ljust(w) for h, w in zip(header, widths))
    out = [line, "-" * len(line)]
    out += ["  ".join(c.ljust(w) for c, w in zip(b, widths)).rstrip() for b in body]
    return "\n".join(out)
