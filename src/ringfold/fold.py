"""Fold a ring: ``fold(spec) -> FoldResult`` (SPEC sections 2-4).

Contract: take immutable specifications (ring, section, material, loading and solver
options), follow the equilibrium path of the ring from the flat state ``theta = 0`` to
``theta_end`` (default ``pi``) with pseudo-arclength continuation, and return a frozen
:class:`FoldResult` holding the path as columns (``theta``, ``moment_bar``,
``energy_bar`` and their derivatives along the path), the states needed to rebuild the
full-ring configuration at every path point, the status and the provenance. A solver
failure is a status with a reason; the converged part of the path is kept.

Normalization: ``M_bar = M R0 / GJ`` is the internal twisting moment at a loading point,
positive while loading (``-k3_bar`` there); ``U_bar = U R0 / GJ`` is the strain energy of
the whole ring. Work conjugacy on the symmetric path: ``dU_bar/dtheta = 4 M_bar``.

Interpretation (snapping point, stable states, packing...) lives in
:mod:`ringfold.analysis`; this module only computes.
"""

from __future__ import annotations

import enum
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .continuation import Branch, ContinuationSettings, SpecialPoint, continue_branch
from .continuation import Status as ContinuationStatus
from .geometry import Ring, SegmentKind
from .rod import QuarterRodProblem, RodOptions
from .section import Material, Section, Stiffness

__all__ = ["Configuration", "FoldPath", "FoldResult", "FoldStatus", "Loading", "Model", "fold"]


class Model(enum.Enum):
    """Which mechanical model computes the fold."""

    ROD = "rod"  # symmetric quarter-ring Kirchhoff rod (SPEC 3)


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
    dtheta_ds`` wherever the path is not vertical.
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
    quaternion_norm_error: np.ndarray
    iterations: np.ndarray

    def __len__(self) -> int:
        return len(self.theta)


@dataclass(frozen=True)
class FoldResult:
    """Everything a fold computed, frozen.

    Attributes
    ----------
    ring, section, material, loading
        The specifications it was computed from.
    model : Model
    options : RodOptions
    continuation : ContinuationSettings
    stiffness : Stiffness
    path : FoldPath
    special_points : list of SpecialPoint
        Turning and branch points of the path (indices into ``path``).
    status : FoldStatus
    message : str
        Why the path ended.
    wall_seconds : float
        Time of the fold computation alone (continuation and state reconstruction).
    quarter_states : (p, nodes, 14) ndarray
        Rod states at every integration node of the solved quarter, per path point.
    node_s : (nodes,) ndarray
        Normalized arc length of the nodes from the symmetric point ``S``.
    node_segment : (nodes,) ndarray of int
        Index of the quarter segment each node belongs to.
    segment_kinds : tuple of SegmentKind
        Kind of each quarter segment.
    """

    ring: Ring
    section: Section
    material: Material
    loading: Loading
    model: Model
    options: RodOptions
    continuation: ContinuationSettings
    stiffness: Stiffness
    path: FoldPath
    special_points: list[SpecialPoint]
    status: FoldStatus
    message: str
    wall_seconds: float
    quarter_states: np.ndarray = field(repr=False)
    node_s: np.ndarray = field(repr=False)
    node_segment: np.ndarray = field(repr=False)
    segment_kinds: tuple[SegmentKind, ...] = field(repr=False)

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
        """Full-ring configuration at path point ``index``, rebuilt by the two symmetries."""
        return _full_ring(self.quarter_states[index], self.node_s, self.ring.R0, float(self.path.theta[index]))

    def index_at(self, theta: float) -> int:
        """Index of the path point whose ``theta`` is closest to ``theta`` (first match)."""
        return int(np.argmin(np.abs(self.path.theta - theta)))


def _full_ring(states: np.ndarray, node_s: np.ndarray, R0: float, theta: float) -> Configuration:
    """Rebuild the whole ring from the quarter ``S -> A`` (SPEC 3, section 4).

    The symmetric path keeps two mirror planes: ``p2 -> -p2`` (through ``A`` and ``B``)
    and ``p3 -> -p3`` (through ``S`` and ``S'``). A mirror image traversed backwards keeps
    a right-handed frame with ``e1 -> R e1``, ``e2 -> R e2``, ``e3 -> -R e3``; the product of
    both mirrors is the rotation by ``pi`` about ``E1`` and maps frames directly.
    """
    # drop the duplicated joint nodes (k1 jumps there but positions and frames agree)
    keep = np.ones(len(node_s), dtype=bool)
    keep[1:] = np.diff(node_s) > 0.0
    s_q = node_s[keep]
    y = states[keep]
    p = y[:, 6:9]
    q0, q1, q2, q3 = y[:, 9], y[:, 10], y[:, 11], y[:, 12]
    frames = np.empty((len(y), 3, 3))
    frames[:, 0] = 2 * np.stack([q0**2 + q1**2 - 0.5, q1 * q2 + q0 * q3, q1 * q3 - q0 * q2], axis=1)
    frames[:, 1] = 2 * np.stack([q1 * q2 - q0 * q3, q0**2 + q2**2 - 0.5, q2 * q3 + q0 * q1], axis=1)
    frames[:, 2] = 2 * np.stack([q1 * q3 + q0 * q2, q2 * q3 - q0 * q1, q0**2 + q3**2 - 0.5], axis=1)
    Lq = s_q[-1]
    mirror2 = np.array([1.0, -1.0, 1.0])
    mirror3 = np.array([1.0, 1.0, -1.0])
    rot = mirror2 * mirror3
    flip = np.array([1.0, 1.0, -1.0])[:, None]  # e3 reversed
    # quarter 1 (S -> A) runs at s from A of 3 Lq .. 4 Lq; the chain from A:
    q2_p = (p * mirror2)[::-1]            # A -> S'
    q2_f = (frames * mirror2 * flip)[::-1]
    q3_p = p * rot                          # S' -> B
    q3_f = frames * rot
    q4_p = (p * mirror3)[::-1]             # B -> S
    q4_f = (frames * mirror3 * flip)[::-1]
    s_rev = Lq - s_q[::-1]
    pts = np.concatenate([q2_p[:-1], q3_p[:-1], q4_p[:-1], p[:-1]])
    frs = np.concatenate([q2_f[:-1], q3_f[:-1], q4_f[:-1], frames[:-1]])
    s = np.concatenate([s_rev[:-1], Lq + s_q[:-1], 2 * Lq + s_rev[:-1], 3 * Lq + s_q[:-1]])
    return Configuration(theta=theta, s=s * R0, points=pts * R0, frames=frs, length=4 * Lq * R0)


def fold(ring: Ring, section: Section = Section(), material: Material = Material(), *,
         loading: Loading = Loading(), model: Model = Model.ROD, options: RodOptions = RodOptions(),
         continuation: ContinuationSettings = ContinuationSettings(),
         progress: Callable[[float], None] | None = None) -> FoldResult:
    """Fold ``ring`` from ``theta = 0`` to ``loading.theta_end`` (SPEC 2-4).

    Parameters
    ----------
    ring
        A ring specification; the rod model needs two mirror symmetries (even ``n``).
    section, material
        Strip section (m) and material (Pa); defaults are the source study's specimen.
    loading
        :class:`Loading`.
    model
        :class:`Model` (only ``ROD`` for now).
    options
        Discretization of the rod model.
    continuation
        Step control of the path following.
    progress
        Called with the fraction of ``theta_end`` reached so far.

    Returns
    -------
    FoldResult
    """
    model = Model(model)
    stiffness = Stiffness(section, material)
    problem = QuarterRodProblem(ring, stiffness.alpha, stiffness.beta, options)
    guess = problem.deployed_guess()
    # load the compiled kernels (on-disk JIT cache) before the clock starts
    problem.evaluate(guess, 0.0)
    problem.states(guess)
    start = time.perf_counter()
    branch = continue_branch(problem, guess, 0.0, loading.theta_end, continuation, progress, parameter_name="theta")
    states = np.array([problem.states(x) for x in branch.x]) if len(branch) else np.zeros((0, 0, 14))
    wall = time.perf_counter() - start
    node_s, node_segment = problem.node_layout()
    path = _path_from_branch(branch, states)
    status = FoldStatus.COMPLETED if branch.status is ContinuationStatus.COMPLETED else FoldStatus.FAILED
    message = branch.message
    if status is not FoldStatus.COMPLETED and len(branch):
        message = f"{message}; path kept up to theta = {branch.lam.max():.4f} rad"
    return FoldResult(
        ring=ring, section=section, material=material, loading=loading, model=model, options=options,
        continuation=continuation, stiffness=stiffness, path=path, special_points=list(branch.special_points),
        status=status, message=message, wall_seconds=wall, quarter_states=states, node_s=node_s,
        node_segment=node_segment, segment_kinds=problem.kinds,
    )


def _path_from_branch(branch: Branch, states: np.ndarray) -> FoldPath:
    if len(branch):
        qnorm = np.abs(np.linalg.norm(states[:, :, 9:13], axis=2) - 1.0).max(axis=1)
        obs, dobs = branch.observables, branch.observables_ds
    else:
        qnorm = np.zeros(0)
        obs = dobs = np.zeros((0, 2))
    return FoldPath(
        theta=branch.lam, moment_bar=obs[:, 0], energy_bar=obs[:, 1], dtheta_ds=branch.tangent_lam,
        dmoment_ds=dobs[:, 0], denergy_ds=dobs[:, 1], arclength=branch.s,
        stability_parity=branch.stability_parity, residual_norm=branch.residual_norm,
        quaternion_norm_error=qnorm, iterations=branch.iterations,
    )
