"""Inverse design: the side curvature that folds into straight-line loops, and the one
that packs smallest (SPEC sections 4 and 6).

Physics. A ring that folds ends at ``theta = pi`` in a flat, force-free state whose
curvature is the natural one shifted by the same constant everywhere; on the three-loop
branch (and the four-loop branch of double-layer rings) the shift is ``+4 pi / L_ring``
(SPEC 6). A side of natural curvature ``c / R0`` is therefore straight in the folded
state when

    c = -4 pi R0 / L_ring(c),                                              (1)

where the ring length depends on ``c`` through the sides (size convention) and the
corners (each turns the tangent by ``2 pi / n - c L_side / R0`` and has length ``rc``
times that turning). :func:`force_free_straight_curvature` solves (1) by Brent's method.

Model-based search (:class:`CurvatureSearch`). The model is asked instead of (1): the
signed folded side curvature ``f(c)`` (mean of ``k1 R0`` on the side nodes at
``theta = pi``, from ``result.curvature_bar[-1]``) is evaluated on a coarse scan, a sign
change between two neighbouring designs that both fold into the same multi-loop state
brackets the root, and :func:`scipy.optimize.brentq` finds it. The smallest packing
ratio is searched by :func:`scipy.optimize.minimize_scalar` (bounded Brent) on the
bracket around the best point of a coarse scan of the admissible range; a minimum at an
end of that range (a cusp) is reported as such. The packing ratio here is exactly
:func:`ringfold.analysis.folded_shape`'s. Folds are cached per curvature, so the two
searches share them.

Designs count as folding when the path reaches ``pi`` and the folded shape has two or
more loops (double-layer rings are not bistable in the energy sense but do fold into
four loops). The symmetric rod model applies to even single-layer polygons; other rings
(double-layer) need the full-ring model, by default on a coarse mesh
(:class:`~ringfold.sweep.SweepSettings`).

What this module does not do: optimize over more than one parameter, or judge designs
by anything but the folded side curvature and the packing ratio.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from .. import shape
from ..analysis import OUTLINE_SUBDIVISIONS, STRAIGHT_SIDE_TOLERANCE, folded_shape, folded_side_curvature, snapping_point
from ..fold import fold
from ..geometry import PolygonRing, SizeConvention, admissible_curvature_range
from ..results import Model
from ..sweep import Design, SweepSettings, design_specs

__all__ = [
    "CurvatureSearch",
    "Evaluation",
    "InverseDesign",
    "MinPacking",
    "NoStraightCurvature",
    "StraightLine",
    "force_free_straight_curvature",
    "inverse_design",
    "ring_length_bar",
]

#: Loops of the folded shape that count as folded (SPEC 4: compact multi-loop state).
MIN_FOLDED_LOOPS = 2


class NoStraightCurvature(ValueError):
    """No admissible curvature folds into straight sides."""


def ring_length_bar(sides: int, curvature: float, layers: int = 1, corner_ratio: float = 0.025,
                    size: SizeConvention = SizeConvention.SOURCE) -> float:
    """``L_ring / R0`` of a (coiled) polygon, from the package's own geometry."""
    ring = PolygonRing(sides, curvature, 1.0, corner_ratio, SizeConvention(size))
    return layers * ring.length


def force_free_straight_curvature(sides: int, layers: int = 1, corner_ratio: float = 0.025,
                                  size: SizeConvention = SizeConvention.SOURCE) -> float:
    """The curvature whose sides are straight in the force-free folded state: root of (1).

    ``g(c) = c + 4 pi R0 / L_ring(c)`` is positive at ``c = 0``; the root is searched on
    the concave part of the admissible range.

    Raises
    ------
    NoStraightCurvature
        When ``g`` is positive on the whole concave range (e.g. the single-layer square:
        its ring is too short, ``4 pi R0 / L_ring`` exceeds every admissible ``|c|``).
    """
    from scipy.optimize import brentq

    size = SizeConvention(size)
    low, _ = admissible_curvature_range(sides, size)

    def g(c):
        return c + 4.0 * math.pi / ring_length_bar(sides, c, layers, corner_ratio, size)

    if g(low) > 0.0:
        raise NoStraightCurvature(
            f"no curvature in the admissible range [{low:.4f}, 0] of a {layers}-layer {sides}-gon makes the "
            f"folded sides straight: at the concave limit c + 4 pi R0 / L_ring = {g(low):.4f} > 0")
    return float(brentq(g, low, 0.0, xtol=1e-14, rtol=8.9e-16))


@dataclass(frozen=True)
class Evaluation:
    """One fold of the search (``nan`` where the design did not fold)."""

    curvature: float
    status: str
    loops: int
    side_curvature_bar: float   # signed mean k1 R0 on the sides at theta = pi
    packing_ratio: float        # ringfold.analysis.folded_shape's (nan until asked for, see evaluate)
    peak_moment: float
    seconds: float
    message: str = ""

    @property
    def folded(self) -> bool:
        return self.status == "completed" and self.loops >= MIN_FOLDED_LOOPS


@dataclass(frozen=True)
class StraightLine:
    """Result of the straight-line search.

    ``curvature`` is the model's root (nan if none was found, see ``message``),
    ``side_curvature_bar`` and ``packing_ratio`` the model's values there;
    ``predicted`` the force-free root of (1) (nan if (1) has none); ``band`` the force-free
    prediction of the curvatures whose folded sides pass the straight-sides criterion
    (``|k1| <= STRAIGHT_SIDE_TOLERANCE * 4 pi / L_ring``).
    """

    curvature: float
    predicted: float
    side_curvature_bar: float
    packing_ratio: float
    bracket: tuple[float, float]
    converged: bool
    folds: int
    band: tuple[float, float]
    message: str


@dataclass(frozen=True)
class MinPacking:
    """Result of the packing search: the curvature of the smallest packing ratio found."""

    curvature: float
    packing_ratio: float
    bracket: tuple[float, float]
    at_limit: bool       # the minimum sits at an end of the searched range (a cusp)
    folds: int
    message: str


@dataclass
class CurvatureSearch:
    """1-D searches over the side curvature of one polygon, layer count and section.

    Parameters
    ----------
    sides, layers, corner_ratio, aspect, nu
        The design, as in :class:`~ringfold.sweep.Design`.
    model
        :class:`~ringfold.results.Model` (or its value) or ``None``: the rod model where it
        applies (even ``n``, one layer), the full-ring model otherwise.
    settings
        :class:`~ringfold.sweep.SweepSettings` (size convention, full-ring mesh).
    progress
        Called as ``progress(evaluation)`` after every new fold or packing measurement
        (the searches do not know in advance how many folds they need).
    """

    sides: int = 6
    layers: int = 1
    corner_ratio: float = 0.025
    aspect: float = 4.0
    nu: float = 0.3
    model: Model | str | None = None
    settings: SweepSettings = field(default_factory=SweepSettings)
    evaluations: dict = field(default_factory=dict, repr=False)
    _results: dict = field(default_factory=dict, repr=False)  # folds whose packing is not yet computed
    progress: Callable[[Evaluation], None] | None = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.model is None:
            self.model = Model.ROD if self.layers == 1 and self.sides % 2 == 0 else Model.DER
        self.model = Model(self.model)
        # validate once, with the package's own messages
        design_specs(self.design(0.0), self.settings)

    # --- evaluations --------------------------------------------------------------
    @property
    def admissible(self) -> tuple[float, float]:
        return admissible_curvature_range(self.sides, self.settings.size)

    def design(self, curvature: float) -> Design:
        return Design(self.sides, self.layers, float(curvature), self.corner_ratio, self.aspect, self.nu, self.model)

    def evaluate(self, curvature: float, *, packing: bool = False) -> Evaluation:
        """Fold at ``curvature`` (cached) and read the folded loops and side curvature.

        With ``packing=True`` the packing ratio is computed too (``folded_shape``'s filled
        area, the expensive part, done only for the folds the packing search needs).
        """
        c = float(curvature)
        ev = self.evaluations.get(c)
        if ev is not None and not (packing and ev.folded and math.isnan(ev.packing_ratio)):
            return ev
        if ev is None:
            ring, section, material, model, options = design_specs(self.design(c), self.settings)
            t0 = time.perf_counter()
            try:
                result = fold(ring, section, material, model=model, options=options)
            except Exception as exc:  # a failed design is a data point, not the end of the search  # noqa: BLE001
                ev = Evaluation(c, "error", 0, math.nan, math.nan, math.nan, time.perf_counter() - t0,
                                f"{type(exc).__name__}: {exc}")
                self.evaluations[c] = ev
                if self.progress is not None:
                    self.progress(ev)
                return ev
            reached = result.status.ok and abs(result.path.theta[-1] - math.pi) < 1e-9
            loops = 0
            if len(result.path):
                # the loop count exactly as folded_shape computes it
                conf = result.configuration(-1)
                loops = int(round(abs(shape.turning_number(shape.project_to_plane(conf.resampled(OUTLINE_SUBDIVISIONS))))))
            mean = folded_side_curvature(result).mean if reached else math.nan
            ev = Evaluation(c, result.status.outcome if reached else "failed", loops, mean, math.nan,
                            snapping_point(result).moment_bar, time.perf_counter() - t0, result.message)
            self._results[c] = result
        if packing and ev.folded:
            t0 = time.perf_counter()
            ratio = float(folded_shape(self._results.pop(c)).packing_ratio)
            ev = replace(ev, packing_ratio=ratio, seconds=ev.seconds + time.perf_counter() - t0)
        self.evaluations[c] = ev
        if self.progress is not None:
            self.progress(ev)
        return ev

    def _scan(self, lo: float, hi: float, count: int, packing: bool = False) -> list[Evaluation]:
        if count < 2:
            raise ValueError(f"scan count must be >= 2, got {count}")
        return [self.evaluate(c, packing=packing) for c in np.linspace(lo, hi, count)]

    # --- straight-line loops ------------------------------------------------------
    def predicted_straight(self) -> float:
        """Force-free root of (1) (nan if none exists in the admissible range)."""
        try:
            return force_free_straight_curvature(self.sides, self.layers, self.corner_ratio, self.settings.size)
        except NoStraightCurvature:
            return math.nan

    def _straight_band(self) -> tuple[float, float]:
        """Force-free curvatures with ``|c + off(c)| <= tol off(c)``, ``off = 4 pi R0 / L_ring``."""
        from scipy.optimize import brentq

        low, _ = self.admissible

        def h(c, factor):
            return c + factor * 4.0 * math.pi / ring_length_bar(self.sides, c, self.layers, self.corner_ratio,
                                                                self.settings.size)

        upper_factor, lower_factor = 1.0 - STRAIGHT_SIDE_TOLERANCE, 1.0 + STRAIGHT_SIDE_TOLERANCE
        if h(low, upper_factor) > 0.0:
            return (math.nan, math.nan)  # even the concave limit bends its folded sides too little
        upper = float(brentq(h, low, 0.0, args=(upper_factor,), xtol=1e-12))
        lower = low if h(low, lower_factor) > 0.0 else float(brentq(h, low, 0.0, args=(lower_factor,), xtol=1e-12))
        return (lower, upper)

    def straight_line(self, *, scan: int = 9, start: str = "scan", domain: tuple[float, float] | None = None,
                      xtol: float = 1e-4, step: float = 0.05) -> StraightLine:
        """The curvature whose folded sides are straight, from the model.

        Parameters
        ----------
        scan
            Points of the coarse scan (ends of ``domain`` included) when ``start="scan"``.
        start
            ``"scan"``: bracket from a scan of ``domain`` (default: the concave part of
            the admissible range, where the root must lie on a branch whose curvature
            shift is positive). ``"prediction"``: bracket from the force-free root of
            (1) widened by ``step``, doubling the width until the model's sign changes
            (fewer folds; the model still decides the root).
        xtol
            Absolute tolerance on ``c`` of Brent's method.
        """
        from scipy.optimize import brentq

        low, _ = self.admissible
        lo, hi = domain if domain is not None else (low, 0.0)
        predicted = self.predicted_straight()
        band = self._straight_band()
        if start not in ("scan", "prediction"):
            raise ValueError(f"start {start!r} is not allowed; allowed: 'scan', 'prediction'")
        n0 = len(self.evaluations)
        if start == "scan":
            bracket = self._bracket_from_scan(lo, hi, scan)
        else:
            bracket = self._bracket_from_prediction(predicted, lo, hi, step)
        if isinstance(bracket, str):
            return StraightLine(math.nan, predicted, math.nan, math.nan, (lo, hi), False, len(self.evaluations) - n0,
                                band, bracket)
        a, b, loops = bracket

        def f(c):
            ev = self.evaluate(c)
            if not ev.folded or ev.loops != loops:
                raise _NotFolded(ev)
            return ev.side_curvature_bar

        try:
            root, info = brentq(f, a.curvature, b.curvature, xtol=xtol, full_output=True)
        except _NotFolded as exc:
            ev = exc.args[0]
            return StraightLine(math.nan, predicted, math.nan, math.nan, (a.curvature, b.curvature), False,
                                len(self.evaluations) - n0, band,
                                f"inside the bracket the design at c = {ev.curvature:.5f} did not fold into "
                                f"{loops} loops ({ev.status}, {ev.loops} loops): {ev.message}")
        at_root = self.evaluate(root, packing=True)
        offset = 4.0 * math.pi / ring_length_bar(self.sides, root, self.layers, self.corner_ratio, self.settings.size)
        # a sign change across a jump (not a root) leaves |f| large where Brent stops
        continuous = abs(at_root.side_curvature_bar) <= 0.05 * offset
        msg = (f"Brent: {info.iterations} iterations, {info.function_calls} calls; {start} bracket "
               f"[{a.curvature:.5f}, {b.curvature:.5f}] on the {loops}-loop branch")
        if not continuous:
            msg = (f"the folded side curvature jumps across c = {root:.5f} ({at_root.side_curvature_bar:.4f} there): "
                   "a change of branch, not a straight-side design")
        return StraightLine(float(root) if continuous else math.nan, predicted, at_root.side_curvature_bar,
                            at_root.packing_ratio, (a.curvature, b.curvature), bool(info.converged and continuous),
                            len(self.evaluations) - n0, band, msg)

    def _bracket_from_scan(self, lo, hi, count):
        evs = self._scan(lo, hi, count)
        pairs = [(a, b) for a, b in zip(evs[:-1], evs[1:])
                 if a.folded and b.folded and a.loops == b.loops
                 and np.sign(a.side_curvature_bar) != np.sign(b.side_curvature_bar)]
        if not pairs:
            table = ", ".join(f"c = {e.curvature:.3f}: {e.side_curvature_bar:.3f} ({e.loops} loops)" for e in evs)
            return (f"no sign change of the folded side curvature between two folding designs on the scan "
                    f"of [{lo:.4f}, {hi:.4f}]: {table}")
        a, b = min(pairs, key=lambda p: abs(p[0].side_curvature_bar) + abs(p[1].side_curvature_bar))
        return a, b, a.loops

    def _bracket_from_prediction(self, predicted, lo, hi, step):
        if not math.isfinite(predicted):
            return "the force-free relation (1) has no root to start from; use start='scan'"
        width = step
        while True:
            a_c, b_c = max(lo, predicted - width), min(hi, predicted + width)
            a, b = self.evaluate(a_c), self.evaluate(b_c)
            if a.folded and b.folded and a.loops == b.loops \
                    and np.sign(a.side_curvature_bar) != np.sign(b.side_curvature_bar):
                return a, b, a.loops
            if (a_c <= lo and b_c >= hi) or width > (hi - lo):
                return (f"no sign change of the folded side curvature around the prediction {predicted:.4f} "
                        f"up to [{a_c:.4f}, {b_c:.4f}] ({a.side_curvature_bar:.4f}, {b.side_curvature_bar:.4f})")
            width *= 2.0

    # --- smallest packing ---------------------------------------------------------
    def min_packing(self, *, scan: int = 9, domain: tuple[float, float] | None = None,
                    xatol: float = 1e-3) -> MinPacking:
        """The curvature of the smallest packing ratio among designs that fold.

        A scan of ``domain`` (default: the whole admissible range, ends included) picks
        the best point; :func:`scipy.optimize.minimize_scalar` (``method="bounded"``)
        refines it between its neighbours. Designs that do not fold get a penalty above
        any packing ratio (they never win).
        """
        from scipy.optimize import minimize_scalar

        lo, hi = domain if domain is not None else self.admissible
        n0 = len(self.evaluations)
        evs = self._scan(lo, hi, scan, packing=True)
        values = [e.packing_ratio if e.folded else math.inf for e in evs]
        if not np.isfinite(values).any():
            return MinPacking(math.nan, math.nan, (lo, hi), False, len(self.evaluations) - n0,
                              "no design of the scan folds into a multi-loop state")
        i = int(np.argmin(values))
        if i in (0, len(evs) - 1):
            # best at an end of the range: a fold just inside tells a boundary minimum from
            # an interior one near the end (bounded Brent would creep to the bound instead)
            end = evs[i].curvature
            inside = self.evaluate(end + (2.0 * xatol if i == 0 else -2.0 * xatol), packing=True)
            if inside.folded and inside.packing_ratio > evs[i].packing_ratio:
                return MinPacking(end, float(evs[i].packing_ratio), (min(end, inside.curvature), max(end, inside.curvature)),
                                  True, len(self.evaluations) - n0,
                                  f"scan minimum at the end c = {end:.4f} of the range and the packing ratio rises "
                                  f"just inside it (c = {inside.curvature:.4f}: {inside.packing_ratio:.5f}): the "
                                  "smallest packing is at the cusp of the admissible range")
        a = evs[max(i - 1, 0)].curvature
        b = evs[min(i + 1, len(evs) - 1)].curvature

        def objective(c):
            ev = self.evaluate(c, packing=True)
            return ev.packing_ratio if ev.folded else 2.0 + abs(c - evs[i].curvature)

        res = minimize_scalar(objective, bounds=(a, b), method="bounded", options={"xatol": xatol})
        # the bounded method never samples the bounds: keep the best fold seen in [a, b]
        seen = [e for c, e in self.evaluations.items() if a <= c <= b and e.folded and math.isfinite(e.packing_ratio)]
        best = min(seen, key=lambda e: e.packing_ratio)
        at_limit = min(abs(best.curvature - lo), abs(best.curvature - hi)) <= 2.0 * xatol
        msg = (f"scan minimum at c = {evs[i].curvature:.4f}; bounded Brent on [{a:.4f}, {b:.4f}]: "
               f"{res.nfev} folds, {'converged' if res.success else res.message}")
        return MinPacking(best.curvature, float(best.packing_ratio), (a, b), bool(at_limit),
                          len(self.evaluations) - n0, msg)


class _NotFolded(Exception):
    pass


@dataclass(frozen=True)
class InverseDesign:
    """Both answers for one polygon and layer count, and how they relate.

    ``folded_straight_ring_curvature`` is ``4 pi R0 / L_ring(0)``: the curvature the sides of
    the straight-sided ring (``c = 0``) take in its folded state; the straight-line design
    satisfies ``c* = -4 pi R0 / L_ring(c*)``, i.e. ``c* = -folded_straight_ring_curvature *
    L_ring(0) / L_ring(c*)`` (``length_ratio``).
    """

    sides: int
    layers: int
    model: str
    straight: StraightLine
    packing: MinPacking | None
    folded_straight_ring_curvature: float
    length_ratio: float
    reference: dict
    seconds: float

    def to_dict(self) -> dict:
        from dataclasses import asdict

        return asdict(self)


#: The source study's straight-line design (SPEC 6): concave hexagon at c = -1.8.
SOURCE_STRAIGHT_HEXAGON = -1.8


def inverse_design(sides: int = 6, layers: int = 1, *, model: Model | str | None = None, corner_ratio: float = 0.025,
                   aspect: float = 4.0, nu: float = 0.3, settings: SweepSettings = SweepSettings(),
                   scan: int = 9, start: str = "scan", packing: bool = True, xtol: float = 1e-4,
                   xatol: float = 1e-3, progress: Callable[[Evaluation], None] | None = None) -> InverseDesign:
    """Run both searches for one polygon and layer count (see :class:`CurvatureSearch`).

    ``reference`` holds, for the single-layer hexagon, the source study's ``c = -1.8``
    with its folded side curvature ratio from the model (is it within the straight-sides
    criterion?) and its distance from the model's straight-line curvature. ``progress``: see
    :class:`CurvatureSearch`.
    """
    t0 = time.perf_counter()
    search = CurvatureSearch(sides, layers, corner_ratio, aspect, nu, model, settings, progress=progress)
    straight = search.straight_line(scan=scan, start=start, xtol=xtol)
    best = search.min_packing(scan=scan, xatol=xatol) if packing else None
    L0 = ring_length_bar(sides, 0.0, layers, corner_ratio, settings.size)
    k0 = 4.0 * math.pi / L0
    ratio = math.nan
    if math.isfinite(straight.curvature):
        ratio = L0 / ring_length_bar(sides, straight.curvature, layers, corner_ratio, settings.size)
    reference = {}
    if sides == 6 and layers == 1:
        ev = search.evaluate(SOURCE_STRAIGHT_HEXAGON, packing=True)
        L = ring_length_bar(sides, SOURCE_STRAIGHT_HEXAGON, layers, corner_ratio, settings.size)
        side_ratio = abs(ev.side_curvature_bar) / (4.0 * math.pi / L)
        reference = {"source_curvature": SOURCE_STRAIGHT_HEXAGON, "side_curvature_bar": ev.side_curvature_bar,
                     "side_curvature_ratio": side_ratio, "straight_by_criterion": bool(side_ratio <= STRAIGHT_SIDE_TOLERANCE),
                     "packing_ratio": ev.packing_ratio,
                     "model_minus_source": straight.curvature - SOURCE_STRAIGHT_HEXAGON}
    return InverseDesign(sides, layers, search.model.value, straight, best, k0, ratio, reference, time.perf_counter() - t0)
