"""The source study's single-layer cases checked against the reference values, with tolerances.

Contract: fold every single-layer case of the source study that the symmetric rod model
covers, and check it against

(a) exact results that any correct implementation must reproduce: the circle's
    three-covered folded state (packing ``1/9``, ``U_bar = 4 pi alpha``, three loops, no
    moment) and, for every case, the energy of the force-free folded state
    ``U_bar(pi) = 8 pi^2 alpha R0 / L_ring`` and its zero moment. These are checked with a
    tolerance a little above the rod model's measured discretization error at its
    default steps (:data:`TOLERANCES`, each with its reason): a failure means a broken
    result, not a coarse mesh;
(b) the folded shapes the source study reports from 3D finite elements: the loop count
    and whether the sides are straight must be the same (exact); its packing ratios are
    shown with the difference explained, not checked: a rod model is not expected to
    reproduce a 3D solid's corners, and nothing is tuned to match.

Every row has a verdict (:attr:`ValidationRow.check`: ``pass``, ``fail`` or ``info``)
and, where ringfold's value differs from the source's, the explanation. Where a listed
curvature lies outside this package's admissible range for the chosen size convention,
the package's own limit is used and the row says so.
"""

from __future__ import annotations

import math
import textwrap
from dataclasses import dataclass

from ..analysis import summarize
from ..fold import fold
from ..geometry import CircleRing, PolygonRing, SizeConvention
from .catalog import REPORTED_FE, SPEC_SINGLE_LAYER_CASES, clamp_to_admissible

__all__ = ["EXPLANATIONS", "TOLERANCES", "Tolerance", "ValidationRow", "format_table", "validation_rows",
           "validation_summary"]

#: Width of the printed table and its notes (characters).
TABLE_WIDTH = 100


@dataclass(frozen=True)
class Tolerance:
    """How close ``computed`` must be to ``reference``.

    ``kind`` is ``"rel"`` (``|c - r| <= value |r|``), ``"abs"`` (``|c - r| <= value``),
    ``"exact"`` (equal) or ``"none"`` (shown, not checked); ``reason`` says why.
    """

    kind: str
    value: float
    reason: str

    def text(self) -> str:
        return {"rel": f"rel {self.value:.0e}", "abs": f"abs {self.value:.0e}", "exact": "exact"}.get(self.kind, "-")


#: The tolerance of each reference, by (source, quantity).
TOLERANCES: dict[tuple[str, str], Tolerance] = {
    ("exact", "energy_at_pi"): Tolerance(
        "rel", 1e-4, "closed form 8 pi^2 alpha R0 / L_ring; the rod model's discretization error at its default "
                     "steps is at most 3e-5 on these cases (fourth order, measured under refinement)"),
    ("exact", "packing_ratio"): Tolerance(
        "rel", 1e-3, "closed form 1/9; the filled area of the discretized folded outline is within 1e-4"),
    ("exact", "loops"): Tolerance("exact", 0.0, "an integer: the turning number of the folded outline"),
    ("exact", "moment_at_pi"): Tolerance(
        "abs", 1e-6, "a force-free folded state carries no moment; the analysis treats |M_bar| below 1e-6 as zero "
                     "(the continuation's Newton tolerance is 1e-10)"),
    ("source study (3D FE)", "loops"): Tolerance("exact", 0.0, "the folded state's loop count is qualitative"),
    ("source study (3D FE)", "straight_sides"): Tolerance("exact", 0.0, "straight or not is qualitative"),
    ("source study (3D FE)", "packing_ratio"): Tolerance(
        "none", math.nan, "not expected to match: the source's 3D solid-element corners are more compliant than a "
                          "rod's, so the values are compared, never tuned to"),
}

#: Why ringfold's value differs from the source study's, by (case, quantity); ``{computed}``
#: and ``{reference}`` are filled in with the row's values (as percentages).
EXPLANATIONS: dict[tuple[str, str], str] = {
    ("6-gon c=-1.8", "packing_ratio"): (
        "packing {computed} against the source's {reference}: the source's 3D solid-element corners are more compliant "
        "than the rod's (the loops' shape at the corners sets the filled area), and its geometry is only partly "
        "stated (size convention, corner arcs). Concave hexagons pack much tighter towards the cusp: the rod "
        "model's packing falls to about 3.7 % at its exactly straight-line design c = -1.948 (`ringfold inverse "
        "--polygon 6`), so a small difference in geometry moves it by a point."),
    ("6-gon c=0", "packing_ratio"): (
        "packing {computed} against the source's {reference}: the same corner compliance and geometry "
        "differences as for c = -1.8, smaller for straight sides."),
}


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

    @property
    def tolerance(self) -> Tolerance:
        return TOLERANCES.get((self.source, self.quantity), Tolerance("none", math.nan, "no reference to check"))

    @property
    def explanation(self) -> str:
        text = EXPLANATIONS.get((self.case, self.quantity), "")
        if not text:
            return ""
        pct = {k: f"{100 * v:.2f} %" if isinstance(v, float) else str(v)
               for k, v in (("computed", self.computed), ("reference", self.reference))}
        return text.format(**pct)

    @property
    def check(self) -> str:
        """``pass``, ``fail`` (outside the tolerance, or a value missing) or ``info`` (not checked)."""
        tol = self.tolerance
        if tol.kind == "none":
            return "info"
        if self.computed is None or (isinstance(self.computed, float) and math.isnan(self.computed)):
            return "fail"
        if tol.kind == "exact":
            return "pass" if self.computed == self.reference else "fail"
        d = abs(float(self.computed) - float(self.reference))
        bound = tol.value * abs(float(self.reference)) if tol.kind == "rel" else tol.value
        return "pass" if d <= bound else "fail"

    def to_dict(self) -> dict:
        tol = self.tolerance
        return {"case": self.case, "quantity": self.quantity, "computed": self.computed, "reference": self.reference,
                "source": self.source, "difference": self.difference if self.reference != "-" else None,
                "tolerance": None if tol.kind == "none" else {"kind": tol.kind, "value": tol.value},
                "tolerance_reason": tol.reason, "check": self.check, "explanation": self.explanation or None,
                "note": self.note or None}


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
            if s.bistable:  # the end is the force-free folded state only when it is a stable state
                rows.append(ValidationRow(name, "moment_at_pi", s.moment_at_end, 0.0, "exact"))
            reported = REPORTED_FE.get((sides, listed), {})
            for quantity in ("loops", "straight_sides", "packing_ratio"):
                if quantity in reported:
                    rows.append(ValidationRow(name, quantity, getattr(s, quantity), reported[quantity],
                                              "source study (3D FE)"))
    return rows


def validation_summary(rows: list[ValidationRow]) -> dict:
    """Counts of ``pass``, ``fail`` and ``info`` rows and whether every checked row passed."""
    counts = {k: sum(1 for r in rows if r.check == k) for k in ("pass", "fail", "info")}
    return {**counts, "ok": counts["fail"] == 0}


def _fmt(v) -> str:
    if v is None:
        return "none"
    if isinstance(v, bool) or isinstance(v, str) or isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.6g}"
    return str(v)


def format_table(rows: list[ValidationRow], width: int = TABLE_WIDTH) -> str:
    """Plain-text table (case, quantity, ringfold, reference, difference, tolerance, check,
    note) and, below it, the numbered notes: the explanations, the clamped curvatures and
    the tolerances' reasons. No line is wider than ``width``."""
    notes: list[str] = []

    def mark(text: str) -> str:
        if not text:
            return ""
        if text not in notes:
            notes.append(text)
        return f"[{notes.index(text) + 1}]"

    header = ("case", "quantity", "ringfold", "reference", "difference", "tolerance", "check", "note")
    body = []
    for r in rows:
        tol = r.tolerance
        refs = [mark(r.explanation), mark(r.note), mark(f"{tol.text() if tol.kind != 'none' else 'not checked'} "
                                                        f"({r.source}, {r.quantity}): {tol.reason}")]
        body.append((r.case, r.quantity, _fmt(r.computed), _fmt(r.reference),
                     _fmt(r.difference) if r.reference != "-" else "", tol.text(), r.check.upper() if r.check == "fail"
                     else r.check, " ".join(x for x in refs if x)))
    widths = [max(len(h), *(len(b[i]) for b in body)) for i, h in enumerate(header)]
    line = "  ".join(h.ljust(w) for h, w in zip(header, widths)).rstrip()
    out = [line, "-" * min(len(line), width)]
    out += ["  ".join(c.ljust(w) for c, w in zip(b, widths)).rstrip() for b in body]
    summary = validation_summary(rows)
    out.append("")
    out.append(f"{summary['pass']} passed, {summary['fail']} failed, {summary['info']} shown without a check")
    out.append("")
    for k, text in enumerate(notes, 1):
        out += textwrap.wrap(text, width=width, initial_indent=f"[{k}] ", subsequent_indent="    ")
    return "\n".join(out)
