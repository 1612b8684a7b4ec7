"""Fold a ring with the symmetric quarter-ring rod model (SPEC 3): path and full ring.

Contract: follow the quarter-ring problem of :mod:`ringfold.rod.model` from the flat ring
to ``theta_end`` with the shared continuation engine and return a :class:`FoldResult`
whose configurations are the whole ring, rebuilt from the quarter by the two mirror
symmetries of the symmetric path.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from ..continuation import Branch, ContinuationSettings, continue_branch
from ..continuation import Status as ContinuationStatus
from ..geometry import Ring
from ..rotations import frames_from_quaternions
from ..results import FoldPath, FoldResult, FoldStatus, Loading, Model
from ..section import Material, Section, Stiffness
from .model import QuarterRodProblem, RodOptions

__all__ = ["solve"]


def full_ring(states: np.ndarray, node_s: np.ndarray, R0: float):
    """Rebuild the whole ring from the quarter ``S -> A`` for all path points at once.

    The symmetric path keeps two mirror planes: ``p2 -> -p2`` (through ``A`` and ``B``)
    and ``p3 -> -p3`` (through ``S`` and ``S'``). A mirror image traversed backwards keeps
    a right-handed frame with ``e1 -> R e1``, ``e2 -> R e2``, ``e3 -> -R e3``, and its
    curvatures are ``(k1, k2, -k3)``; the product of both mirrors is the rotation by
    ``pi`` about ``E1`` and maps frames and curvatures directly.

    Parameters
    ----------
    states : (p, nodes, 14) ndarray
        Quarter states per path point (normalized).
    node_s : (nodes,) ndarray
        Normalized arc length of the quarter nodes from ``S``.

    Returns
    -------
    s : (n,) arc length from ``A`` (m); points (p, n, 3) in m; frames (p, n, 3, 3);
    curvature_bar (p, n, 3).
    """
    # drop the duplicated joint nodes (k1 jumps there but positions and frames agree)
    keep = np.ones(len(node_s), dtype=bool)
    keep[1:] = np.diff(node_s) > 0.0
    s_q = node_s[keep]
    y = states[:, keep]
    p = y[..., 6:9]
    k = y[..., 3:6]
    F = frames_from_quaternions(y[..., 9:13])
    Lq = s_q[-1]
    mirror2 = np.array([1.0, -1.0, 1.0])
    mirror3 = np.array([1.0, 1.0, -1.0])
    rot = mirror2 * mirror3
    flip = np.array([1.0, 1.0, -1.0])[:, None]  # e3 reversed
    kflip = np.array([1.0, 1.0, -1.0])          # k3 reversed
    rev = slice(None, None, -1)
    quarters = [  # (points, frames, curvature, s) from A counterclockwise
        ((p * mirror2)[:, rev], (F * mirror2 * flip)[:, rev], (k * kflip)[:, rev], Lq - s_q[rev]),   # A -> S'
        (p * rot, F * rot, k, Lq + s_q),                                                            # S' -> B
        ((p * mirror3)[:, rev], (F * mirror3 * flip)[:, rev], (k * kflip)[:, rev], 3 * Lq - s_q[rev]),  # B -> S
        (p, F, k, 3 * Lq + s_q),                                                                    # S -> A
    ]
    pts = np.concatenate([q[0][:, :-1] for q in quarters], axis=1)
    frs = np.concatenate([q[1][:, :-1] for q in quarters], axis=1)
    kap = np.concatenate([q[2][:, :-1] for q in quarters], axis=1)
    s = np.concatenate([q[3][:-1] for q in quarters])
    return s * R0, pts * R0, frs, kap


def solve(ring: Ring, section: Section, material: Material, loading: Loading, options: RodOptions,
          continuation: ContinuationSettings, progress: Callable[[float], None] | None = None) -> FoldResult:
    """Fold ``ring`` with the quarter-ring rod model; see :func:`ringfold.fold`."""
    stiffness = Stiffness(section, material)
    problem = QuarterRodProblem(ring, stiffness.alpha, stiffness.beta, options)
    guess = problem.deployed_guess()
    # load the compiled kernels (on-disk JIT cache) before the clock starts
    problem.evaluate(guess, 0.0)
    problem.states(guess)
    start = time.perf_counter()
    branch = continue_branch(problem, guess, 0.0, loading.theta_end, continuation, progress, parameter_name="theta")
    states = np.array([problem.states(x) for x in branch.x]) if len(branch) else np.zeros((0, problem.node_count, 14))
    node_s_quarter, node_segment_quarter = problem.node_layout()
    s, points, frames, curvature = full_ring(states, node_s_quarter, ring.R0)
    wall = time.perf_counter() - start
    ends = np.cumsum([seg.length for seg in ring.segments])
    node_segment = np.minimum(np.searchsorted(ends, s * (1 + 1e-12) + 1e-15 * ring.length, side="right"),
                              len(ring.segments) - 1)
    path = _path_from_branch(branch, states)
    status = FoldStatus.COMPLETED if branch.status is ContinuationStatus.COMPLETED else FoldStatus.FAILED
    message = branch.message
    if status is not FoldStatus.COMPLETED and len(branch):
        message = f"{message}; path kept up to theta = {branch.lam.max():.4f} rad"
    return FoldResult(
        ring=ring, section=section, material=material, loading=loading, model=Model.ROD, options=options,
        continuation=continuation, stiffness=stiffness, path=path, special_points=list(branch.special_points),
        status=status, message=message, wall_seconds=wall, node_s=s, node_segment=node_segment,
        points=points, frames=frames, curvature_bar=curvature,
        model_data={"quarter_states": states, "quarter_node_s": node_s_quarter,
                    "quarter_node_segment": node_segment_quarter, "quarter_segments": ring.quarter_segments(),
                    "unknowns": branch.x},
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
        frame_error=qnorm, iterations=branch.iterations,
    )
