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

from ..continuation import ContinuationSettings, Evaluation, continue_branch, load_kernels
from ..dense import _bordered_lu, _lu_solve, chord_update
from ..geometry import PolygonRing, Ring
from ..loads import is_default_for
from ..pairs import load_pair_search
from ..rotations import frames_from_quaternions
from ..results import FoldResult, Loading, Model, result_from_branch
from ..section import Material, Section, Stiffness
from ..workers import start_helper
from . import _kernels as K
from .model import QuarterRodProblem
from .options import RodOptions

__all__ = ["solve"]


def full_ring(states: np.ndarray, node_s: np.ndarray, R0: float, compiled: bool = True):
    """Rebuild the whole ring from the quarter ``S -> A`` for all path points at once.

    The symmetric path keeps two mirror planes: ``p2 -> -p2`` (through ``A`` and ``B``)
    and ``p3 -> -p3`` (through ``S`` and ``S'``). A mirror image traversed backwards keeps
    a right-handed frame with ``e1 -> R e1``, ``e2 -> R e2``, ``e3 -> -R e3``, and its
    curvatures are ``(k1, k2, -k3)``; the product of both mirrors is the rotation by
    ``pi`` about ``E1`` and maps frames and curvatures directly.

    Parameters
    ----------
    states : (p, nodes, K.WIDTH) ndarray
        Quarter states per path point (normalized).
    node_s : (nodes,) ndarray
        Normalized arc length of the quarter nodes from ``S``.

    compiled
        Build the images in one compiled loop (:func:`~ringfold.rod._kernels.full_ring_images`);
        ``False``: the numpy expressions below (the reference it is tested against).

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
    if compiled:
        Lq = s_q[-1]
        rev = slice(None, None, -1)
        s = np.concatenate([(Lq - s_q[rev])[:-1], (Lq + s_q)[:-1], (3 * Lq - s_q[rev])[:-1], (3 * Lq + s_q)[:-1]])
        pts, frs, kap = K.full_ring_images(np.ascontiguousarray(y), float(R0))
        return s * R0, pts, frs, kap
    p = y[..., K.P_SLICE]
    k = y[..., K.K_SLICE]
    F = frames_from_quaternions(y[..., K.Q_SLICE])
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


def _kernels_loaded() -> bool:
    """Whether this process has already loaded (or compiled) every kernel a rod fold runs."""
    # chord_update stands for the engine's dense kernels: load_kernels calls it after the LU's
    kernels = (K.quarter_system, K.quarter_residual, K.quarter_chord, K.quarter_states_many, K.full_ring_images,
               chord_update)
    return all(kernel.signatures for kernel in kernels)


def _load_kernels(problem: QuarterRodProblem, guess: np.ndarray, R0: float) -> None:
    """Load every kernel a fold runs; on a first run, compile half of them in a helper process.

    This process compiles the Jacobian's kernel, and the shape analysis's pair search that
    a summary of the fold runs next (:func:`ringfold.pairs.close_pairs`), while the helper
    (:func:`_helper_share`) compiles the engine's dense kernels, the chord corrector, the
    states and the full-ring images; then the helper's share loads from the cache.
    """
    helper = start_helper(f"{__name__}:_helper_share", (K.quarter_chord, K.quarter_states_many, K.full_ring_images,
                                                         chord_update, _bordered_lu, _lu_solve))
    try:
        evaluation = problem.evaluate(guess, 0.0)
        if helper is not None:
            load_pair_search()  # this process's other kernel
            helper.join()
    except BaseException:
        if helper is not None:
            helper.stop()
        raise
    _run_kernels(problem, evaluation, guess, R0)


def _run_kernels(problem: QuarterRodProblem, evaluation: Evaluation, guess: np.ndarray, R0: float) -> None:
    """Run the fold's kernels once at ``guess`` (the engine's, with ``evaluation``; the chord
    corrector, the states and the full-ring images), so that numba loads or compiles them."""
    load_kernels(evaluation, guess, problem=problem)
    full_ring(problem.states_many(guess[None, :]), problem.node_layout()[0], R0)
    problem.residual(guess, 0.0)


def _helper_share() -> None:
    """The helper process's share of a first run's compile (see :func:`_load_kernels`): the
    kernels run once on a hexagon, with an identity Jacobian standing in for
    :meth:`~ringfold.rod.model.QuarterRodProblem.evaluate` (its kernel is this process's)."""
    problem = QuarterRodProblem(PolygonRing(6, 0.0), 1.0, 1.0, RodOptions())
    n = problem.size
    _run_kernels(problem, Evaluation(np.zeros(n), np.eye(n), np.ones(n)), problem.deployed_guess(), 1.0)


def solve(ring: Ring, section: Section, material: Material, loading: Loading, options: RodOptions,
          continuation: ContinuationSettings | None = None,
          progress: Callable[[float], None] | None = None) -> FoldResult:
    """Fold ``ring`` with the quarter-ring rod model; see :func:`ringfold.fold`.

    ``continuation`` defaults to :class:`~ringfold.continuation.ContinuationSettings`'s
    defaults (the rod model's residuals are well scaled: Newton to 1e-10).
    """
    if not is_default_for(loading.loads, ring):
        raise ValueError("the rod model folds only the ring's default two-corner loading (both mirror symmetries); "
                         'the full-ring model (model="der") takes any load list')
    continuation = continuation or ContinuationSettings()
    stiffness = Stiffness(section, material)
    problem = QuarterRodProblem(ring, stiffness.alpha, stiffness.beta, options)
    guess = problem.deployed_guess()
    if not _kernels_loaded():  # load them (on-disk JIT cache) before the clock starts, once per process
        _load_kernels(problem, guess, ring.R0)
    start = time.perf_counter()
    branch = continue_branch(problem, guess, 0.0, loading.theta_end, continuation, progress, parameter_name="theta")
    states = problem.states_many(branch.x) if len(branch) else np.zeros((0, problem.node_count, K.WIDTH))
    node_s_quarter, node_segment_quarter = problem.node_layout()
    s, points, frames, curvature = full_ring(states, node_s_quarter, ring.R0)
    wall = time.perf_counter() - start
    qnorm = (np.abs(np.linalg.norm(states[:, :, K.Q_SLICE], axis=2) - 1.0).max(axis=1) if len(branch)
             else np.zeros(0))
    return result_from_branch(
        branch, model=Model.ROD, ring=ring, section=section, material=material, loading=loading, options=options,
        continuation=continuation, stiffness=stiffness, wall_seconds=wall, node_s=s, points=points, frames=frames,
        curvature_bar=curvature, frame_error=qnorm,
        model_data={"quarter_states": states, "quarter_node_s": node_s_quarter,
                    "quarter_node_segment": node_segment_quarter, "quarter_segments": ring.quarter_segments(),
                    "unknowns": branch.x},
    )

