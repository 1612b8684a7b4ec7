"""Specifications of a load case and the frozen result of a fold (SPEC sections 2-4).

Contract: data only. :class:`Loading` (what is prescribed), :class:`Model` (which
mechanical model), and what any model returns: :class:`FoldResult` with the path as
columns (:class:`FoldPath`) and the full-ring configuration at every path point
(:class:`Configuration`), a :class:`FoldStatus` with its reason, and provenance.
Every model (rod, full-ring discrete rod, finite elements) fills the same fields, so
analysis, plots, reports and comparisons work with any of them.

Normalization: ``M_bar = M R0 / GJ`` is the twisting moment at a loading point,
positive while loading; ``U_bar = U R0 / GJ`` is the strain energy of the whole ring;
``k_bar = k R0``. Lengths are in metres.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .continuation import ContinuationSettings, SpecialPoint
from .geometry import Ring, SegmentKind
from .section import Material, Section, Stiffness

__all__ = ["NUMERICS_REVISION", "Configuration", "FoldPath", "FoldResult", "FoldStatus", "Loading", "Model"]

#: Bumped whenever a model's numerics change its results (discretization, tolerances,
#: stiffness choices); part of every cache key, so stale cached folds are not reused.
NUMERICS_REVISION = 3


class Model(enum.Enum):
    """Which mechanical model computes the fold."""

    ROD = "rod"  # symmetric quarter-ring Kirchhoff rod (SPEC 3)
    DER = "der"  # full-ring discrete elastic rod (SPEC 5)
    FE = "fe"    # finite elements through CalculiX


class FoldStatus(enum.Enum):
    """Outcome of a fold."""

    COMPLETED = "completed"          # reached theta_end
    FAILED = "failed"                # continuation stopped early; path kept up to there

    @property
    def ok(self) -> bool:
        return self is FoldStatus.COMPLETED


@dataclass(frozen=True)
class Loading:
    """Prescribed bending angle at the loading points (SPEC 2).

    Parameters
    ----------
    theta_end
        Final bending angle in rad, in ``(0, pi]`` (default ``pi``: fully folded).
    """

    theta_end: float = math.pi

    def __post_init__(self) -> None:
        t = float(self.theta_end)
        if not (0.0 < t <= math.pi + 1e-12):
            raise ValueError(f"theta_end {self.theta_end!r} rad is outside the allowed range (0, pi]")
        object.__setattr__(self, "theta_end", min(t, math.pi))


@dataclass(frozen=True)
class Configuration:
    """Full-ring configuration: centreline and material frame (SI units).

    Attributes
    ----------
    theta : float
        Bending angle in rad.
    s : (n,) ndarray
        Arc length from loading corner ``A`` in m, increasing counterclockwise.
    points : (n, 3) ndarray
        Centreline positions in m (the closing point is not repeated).
    frames : (n, 3, 3) ndarray
        Material frame, rows ``e1`` (along the height ``h``), ``e2`` (along ``t``), ``e3``
        (tangent).
    """

    theta: float
    s: np.ndarray
    points: np.ndarray
    frames: np.ndarray
    length: float

    def resampled(self, subdivisions: int = 4) -> np.ndarray:
        """Centreline points (m) with ``subdivisions`` pieces per node interval.

        Cubic Hermite interpolation of the positions with the exact unit tangents
        ``e3`` as slopes, so polygonal areas and lengths converge at fourth order in the
        node spacing instead of second.
        """
        if subdivisions < 1:
            raise ValueError(f"subdivisions must be >= 1, got {subdivisions}")
        p0 = self.points
        p1 = np.roll(p0, -1, axis=0)
        t0 = self.frames[:, 2]
        t1 = np.roll(t0, -1, axis=0)
        h = np.diff(np.append(self.s, self.length))[:, None, None]
        u = (np.arange(subdivisions) / subdivisions)[None, :, None]
        h00 = 2 * u**3 - 3 * u**2 + 1
        h10 = u**3 - 2 * u**2 + u
        h01 = -2 * u**3 + 3 * u**2
        h11 = u**3 - u**2
        pts = h00 * p0[:, None] + h10 * h * t0[:, None] + h01 * p1[:, None] + h11 * h * t1[:, None]
        return pts.reshape(-1, 3)


@dataclass(frozen=True)
class FoldPath:
    """The equilibrium path, one entry per accepted continuation point.

    All quantities are normalized (``_bar``); derivatives are with respect to the path's
    arclength in the solver's ``(X, theta)`` metric, so ``dU/dtheta = denergy_ds /
    dtheta_ds`` wherever the path is not vertical (NaN where a model provides none).
    ``stability_parity`` is 0 where the stability index under angle control equals that
    of the flat start; ``frame_error`` is the largest departure of the material frames
    from orthonormality (for quaternions: ``max | |q| - 1 |``). ``lowest_eigenvalue``
    (models with a Hessian) is the smallest eigenvalue of the constrained Hessian: the
    path is stable under angle control where it is positive.
    """

    theta: np.ndarray
    moment_bar: np.ndarray
    energy_bar: np.ndarray
    dtheta_ds: np.ndarray
    dmoment_ds: np.ndarray
    denergy_ds: np.ndarray
    arclength: np.ndarray
    stability_parity: np.ndarray
    residual_norm: np.ndarray
    frame_error: np.ndarray
    iterations: np.ndarray
    lowest_eigenvalue: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.theta)


@dataclass(frozen=True)
class FoldResult:
    """Everything a fold computed, frozen; the same fields for every model.

    Attributes
    ----------
    ring, section, material, loading
        The specifications it was computed from.
    model : Model
    options : object
        The model's discretization options (e.g. :class:`~ringfold.rod.RodOptions`).
    continuation : ContinuationSettings or None
        Step control of the path following (None for models that do not use it).
    stiffness : Stiffness
    path : FoldPath
    special_points : list of SpecialPoint
        Turning and branch points of the path (indices into ``path``).
    status : FoldStatus
    message : str
        Why the path ended.
    wall_seconds : float
        Time of the fold computation alone (no imports, JIT loading, analysis or plots).
    node_s : (n,) ndarray
        Arc length of the configuration nodes from loading corner ``A`` in m, increasing
        counterclockwise (the deployed ring's sense).
    node_segment : (n,) ndarray of int
        Index into ``ring.segments`` of the piece each node lies on (a node exactly at a
        joint belongs to the piece that starts there).
    points : (p, n, 3) ndarray
        Centreline at every path point, m.
    frames : (p, n, 3, 3) ndarray
        Material frames (rows ``e1, e2, e3``) at every path point.
    curvature_bar : (p, n, 3) ndarray
        ``(k1, k2, k3) R0`` at the nodes (at joints ``k1`` belongs to either side).
    model_data : dict
        Model-specific extras (e.g. the rod model's quarter states).
    """

    ring: Ring
    section: Section
    material: Material
    loading: Loading
    model: Model
    options: Any
    continuation: ContinuationSettings | None
    stiffness: Stiffness
    path: FoldPath
    special_points: list[SpecialPoint]
    status: FoldStatus
    message: str
    wall_seconds: float
    node_s: np.ndarray = field(repr=False)
    node_segment: np.ndarray = field(repr=False)
    points: np.ndarray = field(repr=False)
    frames: np.ndarray = field(repr=False)
    curvature_bar: np.ndarray = field(repr=False)
    model_data: dict = field(default_factory=dict, repr=False)

    @property
    def theta(self) -> np.ndarray:
        return self.path.theta

    @property
    def moment(self) -> np.ndarray:
        """Twisting moment at a loading point in N m (``M_bar GJ / R0``)."""
        return self.path.moment_bar * self.stiffness.GJ / self.ring.R0

    @property
    def energy(self) -> np.ndarray:
        """Strain energy of the whole ring in J (``U_bar GJ / R0``)."""
        return self.path.energy_bar * self.stiffness.GJ / self.ring.R0

    @property
    def ring_length_bar(self) -> float:
        """``L_ring / R0``."""
        return self.ring.length / self.ring.R0

    def configuration(self, index: int) -> Configuration:
        """Full-ring configuration at path point ``index``."""
        index = range(len(self.path))[index]
        return Configuration(theta=float(self.path.theta[index]), s=self.node_s, points=self.points[index],
                             frames=self.frames[index], length=self.ring.length)

    def nodes_of_kind(self, kind: SegmentKind, *, interior: bool = True) -> np.ndarray:
        """Boolean mask of the nodes on pieces of ``kind`` (without joint nodes if ``interior``)."""
        kinds = np.array([seg.kind is kind for seg in self.ring.segments])
        mask = kinds[self.node_segment]
        if interior:
            ends = np.concatenate([[0.0], np.cumsum([seg.length for seg in self.ring.segments])])
            gap = np.min(np.abs(self.node_s[:, None] - ends[None, :]), axis=1)
            mask &= gap > 1e-9 * self.ring.length
        return mask

    def index_at(self, theta: float) -> int:
        """Index of the path point whose ``theta`` is closest to ``theta`` (first match)."""
        return int(np.argmin(np.abs(self.path.theta - theta)))


