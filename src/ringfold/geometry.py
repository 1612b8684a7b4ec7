"""Deployed ring geometries (SPEC section 1).

Contract: immutable, validated ring specifications that describe the flat, stress-free
centreline as a closed chain of :class:`Segment` pieces of constant natural curvature,
together with everything derived from that chain alone: the admissible curvature range,
the deployed centreline and its natural curvature along arc length, the enclosed area,
and the quarter of the ring that the symmetric rod model solves.

Placement and orientation (shared by every model): the ring lies in the ``E2-E3`` plane,
centred at the origin, and is traversed counterclockwise seen from ``+E1``. The chain
starts at the middle of the loading corner ``A`` on the ``+E3`` axis, where the tangent is
``-E2``; for regular polygons of even ``n`` the opposite corner ``B`` is on the ``-E3``
axis. Positive curvature turns the tangent counterclockwise (the same way as the ring):
a convex side (``c > 0``) and an ordinary corner have positive curvature.

Units: lengths in metres (any consistent unit works, results are normalized by ``R0``).
This module does not know about loads, stiffness or solvers.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

__all__ = [
    "CircleRing",
    "CurvatureOutOfRange",
    "PolygonRing",
    "Ring",
    "Segment",
    "SegmentKind",
    "SizeConvention",
    "admissible_curvature_range",
]


class SizeConvention(enum.Enum):
    """How a curved polygon is sized from ``R0`` (SPEC section 1).

    ``LENGTH``: each side keeps the straight reference side length ``2 R0 sin(pi/n)``.
    ``CIRCUMRADIUS``: the outermost points of the sharp-cornered polygon lie on the circle
    of radius ``R0`` (vertices for concave and slightly convex sides, side midpoints once
    they bulge beyond the vertices). ``SOURCE`` (default): ``LENGTH`` for concave sides,
    ``CIRCUMRADIUS`` for convex ones; continuous at ``c = 0``.

    In every convention a corner arc of radius ``rc`` is inserted at each vertex and turns
    the tangent by whatever the vertex needs; sides are never trimmed.
    """

    LENGTH = "length"
    CIRCUMRADIUS = "circumradius"
    SOURCE = "source"


class SegmentKind(enum.Enum):
    """What a piece of the chain is, for reporting (e.g. straightness of folded sides)."""

    SIDE = "side"
    CORNER = "corner"
    ARC = "arc"


class CurvatureOutOfRange(ValueError):
    """A side curvature outside the admissible range of the ring."""


@dataclass(frozen=True)
class Segment:
    """A piece of the centreline with constant natural curvature.

    Parameters
    ----------
    length
        Arc length in m (``>= 0``; zero-length corners occur where sides meet smoothly).
    curvature
        Natural curvature ``k1_0`` in 1/m, positive when turning counterclockwise.
    kind
        What the piece is.
    """

    length: float
    curvature: float
    kind: SegmentKind = SegmentKind.ARC

    @property
    def turning(self) -> float:
        """Tangent turning angle ``curvature * length`` in rad."""
        return self.curvature * self.length


def _split_segments(segments: tuple[Segment, ...], s_start: float, s_end: float) -> tuple[Segment, ...]:
    """The part of a chain between arc lengths ``s_start < s_end`` (m), pieces cut as needed."""
    out = []
    s = 0.0
    for seg in segments:
        a, b = max(s, s_start), min(s + seg.length, s_end)
        # keep zero-length pieces that sit strictly inside the window (smooth joints)
        if b > a or (seg.length == 0.0 and s_start < s < s_end):
            out.append(Segment(b - a if b > a else 0.0, seg.curvature, seg.kind))
        s += seg.length
    return tuple(out)


def _turtle(segments: tuple[Segment, ...], start: complex, heading: float, samples: np.ndarray | None = None):
    """Walk a chain of arcs in the plane (complex ``y + i z``).

    Returns the joint positions and headings, and if ``samples`` (arc lengths, sorted) is
    given, the positions and headings there too.
    """
    joints = [start]
    headings = [heading]
    pos, phi = start, heading
    for seg in segments:
        pos, phi = _advance(pos, phi, seg.curvature, seg.length)
        joints.append(pos)
        headings.append(phi)
    return np.array(joints), np.array(headings)


def _advance(pos: complex, phi: float, kappa: float, length: float):
    """Position and heading after an arc of curvature ``kappa`` and ``length`` from ``pos``."""
    dphi = kappa * length
    if abs(dphi) < 1e-8:
        # series of (exp(i dphi) - 1) / (i kappa) for a nearly straight piece
        step = length * (1.0 + 0.5j * dphi - dphi * dphi / 6.0)
    else:
        step = (np.exp(1j * dphi) - 1.0) / (1j * kappa)
    return pos + np.exp(1j * phi) * step, phi + dphi


class Ring:
    """A closed, flat, stress-free ring described by a chain of segments.

    Subclasses define :attr:`segments` (starting at the middle of loading corner ``A``)
    and :attr:`R0`. Everything else is derived here.
    """

    R0: float

    @property
    def segments(self) -> tuple[Segment, ...]:  # pragma: no cover - abstract
        raise NotImplementedError

    @property
    def description(self) -> str:  # pragma: no cover - abstract
        raise NotImplementedError

    @property
    def has_double_mirror_symmetry(self) -> bool:
        """Whether the ring has mirror planes through ``A``-``B`` and orthogonal to it."""
        return False

    # --- derived quantities -------------------------------------------------------
    @cached_property
    def length(self) -> float:
        """Total centreline length ``L_ring`` in m."""
        return float(sum(s.length for s in self.segments))

    @cached_property
    def _joints(self):
        joints, headings = _turtle(self.segments, 0j, math.pi)
        closure = abs(joints[-1] - joints[0])
        if closure > 1e-9 * self.length:
            raise ValueError(f"ring chain does not close (gap {closure:.3e} m)")
        return joints, headings

    @cached_property
    def _placement(self) -> complex:
        """Offset that puts the ring's centre at the origin (m, complex ``y + i z``)."""
        return -self._centre()

    def _centre(self) -> complex:
        """Centre of the chain walked from ``A`` at the origin (m, complex ``y + i z``).

        The generic ring uses the area centroid of a dense sampling; rings with
        rotational symmetry override this with an exact expression.
        """
        joints, headings = self._joints
        pts = []
        for seg, p0, h0 in zip(self.segments, joints[:-1], headings[:-1]):
            n = max(2, math.ceil(abs(seg.turning) / math.radians(1.0)), math.ceil(64 * seg.length / self.length))
            for sl in np.linspace(0.0, seg.length, n, endpoint=False):
                pts.append(_advance(p0, h0, seg.curvature, sl)[0])
        z = np.array(pts)
        x, y = z.real, z.imag
        cross = x * np.roll(y, -1) - np.roll(x, -1) * y
        a = 0.5 * cross.sum()
        cx = ((x + np.roll(x, -1)) * cross).sum() / (6 * a)
        cy = ((y + np.roll(y, -1)) * cross).sum() / (6 * a)
        return complex(cx, cy)

    def _signed_area(self) -> float:
        """Signed area (m^2) bounded by the chain: joint polygon plus circular segments."""
        joints, _ = self._joints
        area = 0.0
        for seg, p0, p1 in zip(self.segments, joints[:-1], joints[1:]):
            area += 0.5 * (p0.real * p1.imag - p0.imag * p1.real)
            psi = seg.turning
            if seg.curvature != 0.0 and abs(psi) > 0.0:
                # segment between the arc and its chord; positive when the arc bulges
                # to the right of the travel direction (counterclockwise arcs)
                area += 0.5 * (psi - math.sin(psi)) / seg.curvature**2
        return area

    @cached_property
    def area(self) -> float:
        """Area enclosed by the deployed centreline in m^2 (exact for the arc chain)."""
        return abs(self._signed_area())

    def centreline(self, spacing: float | None = None, *, max_turning: float = math.radians(3.0)):
        """Sample the deployed centreline.

        Parameters
        ----------
        spacing
            Maximum arc-length spacing in m (default ``R0 / 50``).
        max_turning
            Maximum tangent turning between samples in rad (resolves the corners).

        Returns
        -------
        s : (n,) ndarray
            Arc length from corner ``A`` in m (the closing point ``s = L_ring`` excluded).
        points : (n, 3) ndarray
            Positions in m (``x = 0``: the ring lies in the ``E2-E3`` plane).
        curvature : (n,) ndarray
            Natural curvature ``k1_0`` in 1/m of the segment each sample starts
            (samples at a joint belong to the segment that starts there).
        """
        if spacing is None:
            spacing = self.R0 / 50.0
        if spacing <= 0:
            raise ValueError(f"spacing must be positive, got {spacing}")
        joints, headings = self._joints
        offset = self._placement
        s_all, pts, kap = [], [], []
        s0 = 0.0
        for seg, p0, h0 in zip(self.segments, joints[:-1], headings[:-1]):
            if seg.length == 0.0:
                continue
            n = max(1, math.ceil(seg.length / spacing), math.ceil(abs(seg.turning) / max_turning))
            local = np.arange(n) * (seg.length / n)
            for sl in local:
                p, _ = _advance(p0, h0, seg.curvature, sl)
                p = p + offset
                s_all.append(s0 + sl)
                pts.append((0.0, p.real, p.imag))
                kap.append(seg.curvature)
            s0 += seg.length
        return np.array(s_all), np.array(pts), np.array(kap)

    def natural_curvature(self, s) -> np.ndarray:
        """Natural curvature ``k1_0`` (1/m) at arc lengths ``s`` (m, taken modulo ``L_ring``).

        At a joint the value of the segment that starts there is returned.
        """
        s = np.mod(np.asarray(s, dtype=float), self.length)
        ends = np.cumsum([seg.length for seg in self.segments])
        idx = np.searchsorted(ends, s, side="right")
        idx = np.minimum(idx, len(self.segments) - 1)
        kap = np.array([seg.curvature for seg in self.segments])
        return kap[idx]

    def quarter_segments(self) -> tuple[Segment, ...]:
        """The quarter from the symmetric point ``S`` (on ``+E2``) to corner ``A`` (SPEC 3).

        Returns the pieces in the order the symmetric rod model integrates them
        (``S`` first); they are the last quarter of the chain that starts at ``A``.
        """
        if not self.has_double_mirror_symmetry:
            raise ValueError(
                f"{self.description} has no pair of orthogonal mirror axes through its loading "
                "corners; the symmetric quarter-ring model needs an even number of sides "
                "(use the full-ring model for other rings)"
            )
        L = self.length
        return _split_segments(self.segments, 0.75 * L, L)

    @cached_property
    def symmetric_point(self) -> np.ndarray:
        """Deployed position (m) of the symmetric point ``S`` at ``s = 3 L_ring / 4``."""
        head = _split_segments(self.segments, 0.0, 0.75 * self.length)
        joints, _ = _turtle(head, 0j, math.pi)
        p = joints[-1] + self._placement
        return np.array([0.0, p.real, p.imag])

    @cached_property
    def loading_point(self) -> np.ndarray:
        """Deployed position (m) of loading corner ``A`` (on ``+E3``)."""
        p = self._placement
        return np.array([0.0, p.real, p.imag])


def _side_length_circumradius(n: int, c: float, R0: float) -> float:
    """Side arc length of the sharp polygon whose outermost points lie on radius ``R0``."""
    a = math.pi / n
    if c == 0.0:
        return 2.0 * R0 * math.sin(a)
    Rn = R0 / abs(c)
    half_chord = R0 * math.sin(a)
    if c < 0.0:
        # vertices on R0, side bowing inward through them
        return 2.0 * Rn * math.asin(min(1.0, half_chord / Rn))
    # convex: first try vertices on R0 (minor arc through them)
    if Rn >= half_chord:
        sagitta = Rn - math.sqrt(Rn * Rn - half_chord * half_chord)
        if R0 * math.cos(a) + sagitta <= R0:
            return 2.0 * Rn * math.asin(half_chord / Rn)
    # otherwise the side midpoint is outermost: arc centre C at d = R0 - Rn on the bisector;
    # in the triangle (O, C, vertex) the angle at the vertex is asin(d sin a / Rn), so the
    # arc's half-angle seen from C is a + asin((c - 1) sin a) (pi/2 + a at the cusp)
    gamma = math.asin(min(1.0, (c - 1.0) * math.sin(a)))
    return 2.0 * (a + gamma) * Rn


def _side_length(n: int, c: float, R0: float, size: SizeConvention) -> float:
    if size is SizeConvention.LENGTH or (size is SizeConvention.SOURCE and c <= 0.0):
        return 2.0 * R0 * math.sin(math.pi / n)
    return _side_length_circumradius(n, c, R0)


def admissible_curvature_range(sides: int, size: SizeConvention = SizeConvention.SOURCE) -> tuple[float, float]:
    """Range of normalized side curvature ``c = R0/Rn`` for a regular ``sides``-gon.

    The limits are where two adjacent sides meet tangentially with a cusp (the corner
    would have to turn the tangent by ``+pi`` at the concave limit, ``-pi`` at the
    convex one). They do not depend on ``R0`` or the corner radius.

    Returns
    -------
    (low, high)
        Hexagon under ``SOURCE``: ``(-2 pi / 3, 3)``.
    """
    n = _check_sides(sides)
    size = SizeConvention(size)
    a = math.pi / n
    low_length = -(math.pi - 2 * a) / (2 * math.sin(a))
    high_length = (math.pi + 2 * a) / (2 * math.sin(a))
    low_circ = -1.0 / math.tan(a)
    high_circ = 1.0 + 1.0 / math.sin(a)
    if size is SizeConvention.LENGTH:
        return (low_length, high_length)
    if size is SizeConvention.CIRCUMRADIUS:
        return (low_circ, high_circ)
    return (low_length, high_circ)


def _check_sides(sides) -> int:
    if isinstance(sides, bool) or not isinstance(sides, (int, np.integer)) or sides < 3:
        raise ValueError(f"number of sides must be an integer >= 3, got {sides!r}")
    return int(sides)


_RANGE_SLACK = 1e-9  # relative tolerance when a curvature sits exactly on a limit


@dataclass(frozen=True)
class PolygonRing(Ring):
    """Regular ``n``-gon with naturally curved sides and rounded corners (SPEC section 1).

    Parameters
    ----------
    sides
        Number of sides ``n >= 3``.
    curvature
        Normalized side curvature ``c = R0 / Rn``: ``< 0`` concave, ``0`` straight,
        ``> 0`` convex. Must lie in :func:`admissible_curvature_range`.
    R0
        Size in m: circumradius of the straight reference polygon (default 0.2 m).
    corner_radius
        ``rc`` in m, ``0 < rc <= R0`` (default 5 mm).
    size
        :class:`SizeConvention` (default ``SOURCE``).
    """

    sides: int = 6
    curvature: float = 0.0
    R0: float = 0.2
    corner_radius: float = 5e-3
    size: SizeConvention = SizeConvention.SOURCE

    def __post_init__(self) -> None:
        n = _check_sides(self.sides)
        object.__setattr__(self, "sides", n)
        object.__setattr__(self, "size", SizeConvention(self.size))
        R0 = float(self.R0)
        if not math.isfinite(R0) or R0 <= 0:
            raise ValueError(f"R0 must be a positive length, got {self.R0!r}")
        object.__setattr__(self, "R0", R0)
        rc = float(self.corner_radius)
        if not math.isfinite(rc) or not (0.0 < rc <= R0):
            raise ValueError(f"corner_radius {self.corner_radius!r} m is outside the allowed range (0, R0 = {R0}]")
        object.__setattr__(self, "corner_radius", rc)
        c = float(self.curvature)
        low, high = admissible_curvature_range(n, self.size)
        slack = _RANGE_SLACK * max(1.0, abs(c))
        if not math.isfinite(c) or c < low - slack or c > high + slack:
            raise CurvatureOutOfRange(
                f"curvature {c!r} is outside [{low:.4f}, {high:.4f}] for a {n}-gon "
                f"with rc = {rc / R0:.4g} R0 under the '{self.size.value}' size convention "
                "(beyond the limits adjacent sides would cross after meeting in a cusp)"
            )
        object.__setattr__(self, "curvature", min(max(c, low), high))

    @property
    def description(self) -> str:
        return f"{self.sides}-gon ring, c = {self.curvature:g}, rc/R0 = {self.corner_radius / self.R0:.4g}, size {self.size.value}"

    @property
    def has_double_mirror_symmetry(self) -> bool:
        return self.sides % 2 == 0

    def _centre(self) -> complex:
        # the side end points form an n-fold symmetric set around the centre
        joints, _ = self._joints
        ends = [p for seg, p0, p1 in zip(self.segments, joints[:-1], joints[1:]) if seg.kind is SegmentKind.SIDE for p in (p0, p1)]
        return complex(np.mean(ends))

    @cached_property
    def side_length(self) -> float:
        """Arc length of one side in m (without the corner arcs)."""
        return _side_length(self.sides, self.curvature, self.R0, self.size)

    @cached_property
    def corner_turning(self) -> float:
        """Tangent turning angle of one corner arc in rad (``2 pi / n`` minus the side's)."""
        return 2.0 * math.pi / self.sides - self.curvature * self.side_length / self.R0

    @cached_property
    def segments(self) -> tuple[Segment, ...]:
        """Chain from the middle of corner ``A``: half corner, side, corner, ..., half corner."""
        rc, tau = self.corner_radius, self.corner_turning
        corner_len = rc * abs(tau)
        corner_k = math.copysign(1.0 / rc, tau) if tau != 0.0 else 1.0 / rc
        side = Segment(self.side_length, self.curvature / self.R0, SegmentKind.SIDE)
        half = Segment(0.5 * corner_len, corner_k, SegmentKind.CORNER)
        full = Segment(corner_len, corner_k, SegmentKind.CORNER)
        chain = [half, side]
        for _ in range(self.sides - 1):
            chain += [full, side]
        chain.append(half)
        return tuple(chain)


@dataclass(frozen=True)
class CircleRing(Ring):
    """Circular ring of radius ``R0`` (m): the limit of one arc all round."""

    R0: float = 0.2

    def __post_init__(self) -> None:
        R0 = float(self.R0)
        if not math.isfinite(R0) or R0 <= 0:
            raise ValueError(f"R0 must be a positive length, got {self.R0!r}")
        object.__setattr__(self, "R0", R0)

    @property
    def description(self) -> str:
        return "circular ring"

    @property
    def has_double_mirror_symmetry(self) -> bool:
        return True

    def _centre(self) -> complex:
        # walking from A with tangent -E2, the centre lies R0 to the left (towards -E3)
        return -1j * self.R0

    @cached_property
    def segments(self) -> tuple[Segment, ...]:
        return (Segment(2.0 * math.pi * self.R0, 1.0 / self.R0, SegmentKind.ARC),)
