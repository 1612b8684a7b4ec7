"""States along computed branches of a folding problem (model-free).

Contract: on a branch of ``R(x, theta) = 0`` whose observables are ``[M_bar, U_bar]``
(every folding problem of the package), the unloaded states are the points where the
moment vanishes (SPEC 8). :func:`zeros_of_moment` finds them (cubic Hermite roots in the
branch's arclength, refined by Newton on the extended system ``R = 0, M = 0`` in
``(x, theta)``), and :func:`energy_peaks` gives the largest energy between two positions of
a branch, for the barriers (``dU/ds = 4 M dtheta/ds``: between two zeros of ``M`` the energy
is monotone except at folds in ``theta``, where the Hermite piece's extremum is taken).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..continuation import Branch, tangent_and_det_sign
from ..interpolation import hermite, hermite_root, hermite_stationary_points
from ..results import FoldResult, Model
from .state import Stability, State, state_shape

__all__ = ["PATH_STABILITY", "BranchState", "MomentZero", "energy_peak", "path_stability", "states_on_diagram",
           "zeros_of_moment"]

#: What the stability of a state found on a folding branch means.
PATH_STABILITY = ("the stability index along the folding path (parity of det R_x from the flat start) and "
                  "dM/dtheta > 0 (a free ring is under moment control)")


@dataclass(frozen=True)
class MomentZero:
    """A point of a branch where ``M_bar = 0``: an unloaded state.

    Attributes
    ----------
    x : (n,) ndarray
    theta : float
    s : float
        Arclength along the branch.
    interval : int
        Index ``i`` of the recorded interval ``[i, i + 1]`` it lies in (or the point itself
        at an end).
    dM_dtheta : float
        Slope of the moment against the bending angle there (NaN at a vertical point).
    residual : float
        ``max |(R, M)|`` after refinement.
    """

    x: np.ndarray
    theta: float
    s: float
    interval: int
    dM_dtheta: float
    residual: float


def _refine(problem, x: np.ndarray, theta: float, tolerance: float, iterations: int = 20):
    """Newton on ``R(x, theta) = 0, M(x, theta) = 0`` in ``(x, theta)`` (dense or sparse)."""
    import scipy.sparse
    import scipy.sparse.linalg

    x = np.array(x, dtype=float)
    for _ in range(iterations):
        ev = problem.evaluate(x, theta)
        r = np.append(ev.residual, ev.observables[0])
        norm = float(np.max(np.abs(r)))
        if norm <= tolerance:
            return x, theta, norm
        m_x = ev.observables_x[0]
        m_th = 0.0 if ev.observables_lam is None else float(ev.observables_lam[0])
        if scipy.sparse.issparse(ev.jac_x):
            J = scipy.sparse.bmat([[ev.jac_x, scipy.sparse.csc_matrix(ev.jac_lam[:, None])],
                                   [scipy.sparse.csc_matrix(m_x[None, :]), np.array([[m_th]])]], format="csc")
            d = scipy.sparse.linalg.spsolve(J, -r)
        else:
            n = len(x)
            J = np.empty((n + 1, n + 1))
            J[:n, :n], J[:n, n], J[n, :n], J[n, n] = ev.jac_x, ev.jac_lam, m_x, m_th
            d = np.linalg.solve(J, -r)
        if not np.all(np.isfinite(d)):
            break
        x, theta = x + d[:-1], theta + float(d[-1])
    ev = problem.evaluate(x, theta)
    return x, theta, float(np.max(np.abs(np.append(ev.residual, ev.observables[0]))))


def zeros_of_moment(problem, branch: Branch, *, tolerance: float = 1e-10, end_tolerance: float = 1e-6) -> list[MomentZero]:
    """The unloaded states along ``branch``, in order of arclength.

    A recorded point with ``|M_bar| <= end_tolerance * max |M_bar|`` (the flat start, a
    force-free end) is a zero as it is; a sign change between two recorded points is
    located on the branch's cubic Hermite pieces and refined by Newton on the extended
    system to ``tolerance``.
    """
    M = branch.observables[:, 0]
    dM = branch.observables_ds[:, 0]
    scale = max(float(np.max(np.abs(M))), 1e-300) if len(M) else 1.0
    out: list[MomentZero] = []

    def slope(i, dm=None, dth=None):
        dm = dM[i] if dm is None else dm
        dth = branch.tangent_lam[i] if dth is None else dth
        return float(dm / dth) if abs(dth) > 1e-12 else math.nan

    for i in range(len(M)):
        if abs(M[i]) <= end_tolerance * scale and (i == 0 or i == len(M) - 1):
            out.append(MomentZero(branch.x[i].copy(), float(branch.lam[i]), float(branch.s[i]), i, slope(i),
                                  float(abs(M[i]))))
        ends_at_zero = i + 1 == len(M) - 1 and abs(M[i + 1]) <= end_tolerance * scale
        starts_at_zero = i == 0 and abs(M[i]) <= end_tolerance * scale
        if i + 1 < len(M) and M[i] * M[i + 1] < 0.0 and not ends_at_zero and not starts_at_zero:
            h = branch.s[i + 1] - branch.s[i]
            u = hermite_root(M[i], M[i + 1], dM[i] * h, dM[i + 1] * h)
            x = hermite(branch.x[i], branch.x[i + 1], branch.tangent_x[i] * h, branch.tangent_x[i + 1] * h, u)
            theta = float(hermite(branch.lam[i], branch.lam[i + 1], branch.tangent_lam[i] * h,
                                  branch.tangent_lam[i + 1] * h, u))
            x, theta, residual = _refine(problem, x, theta, tolerance)
            ev = problem.evaluate(x, theta)
            # slope of M(theta) on the branch there: dM/dtheta = (M_x . t_x + M_theta t_lam) / t_lam
            (t_x, t_lam), _ = tangent_and_det_sign(ev, (branch.tangent_x[i], float(branch.tangent_lam[i])))
            m_th = 0.0 if ev.observables_lam is None else float(ev.observables_lam[0])
            dmds = float(ev.observables_x[0] @ t_x) + m_th * t_lam
            out.append(MomentZero(x, theta, float(branch.s[i] + u * h), i, slope(i, dmds, t_lam), residual))
    return out


def energy_peak(branch: Branch, s_from: float, s_to: float) -> float:
    """The largest ``U_bar`` on ``branch`` between arclengths ``s_from < s_to``.

    From the recorded points inside, the Hermite pieces' interior maxima, and the
    interpolated ends.
    """
    s, U, dU = branch.s, branch.observables[:, 1], branch.observables_ds[:, 1]
    best = -math.inf
    for i in range(len(s) - 1):
        a, b = s[i], s[i + 1]
        if b < s_from or a > s_to:
            continue
        h = b - a
        lo, hi = max(0.0, (s_from - a) / h), min(1.0, (s_to - a) / h)
        candidates = [lo, hi] + [u for u in hermite_stationary_points(U[i], U[i + 1], dU[i] * h, dU[i + 1] * h)
                                 if lo <= u <= hi]
        for u in candidates:
            best = max(best, float(hermite(U[i], U[i + 1], dU[i] * h, dU[i + 1] * h, u)))
    return best


@dataclass(frozen=True)
class BranchState:
    """A state and where it lies: branch id, arclength on the branch."""

    state: State
    branch: int
    s: float


def path_stability(zero: MomentZero, parity: int, on_folding_path: bool) -> Stability:
    """The free ring's stability of a zero of the moment on a branch (SPEC 8).

    On the folding path (from the flat ring, a minimum): unstable where the stability
    index under angle control is odd, else stable where ``dM/dtheta > 0``. On a switched
    branch the index has no reference here: undecided.
    """
    if not on_folding_path:
        return Stability.UNDECIDED
    if parity != 0:
        return Stability.UNSTABLE
    if zero.theta == 0.0:
        return Stability.STABLE  # the flat, stress-free ring: the energy's minimum
    if not math.isfinite(zero.dM_dtheta):
        return Stability.UNDECIDED
    return Stability.STABLE if zero.dM_dtheta > 0.0 else Stability.UNSTABLE


def states_on_diagram(problem, diagram, model: Model, stability_basis: str,
                      configuration: Callable[[np.ndarray, float], FoldResult]):
    """The states on every branch of a folding problem's bifurcation diagram.

    ``configuration(x, theta)`` is the one-point :class:`FoldResult` of a solution.
    Returns ``(states, barriers)``: a :class:`BranchState` per zero of the moment (in the
    order of the branches and of the arclength along each) and, for consecutive states
    along a branch, ``(start, end, height, peak)`` with the largest energy between them
    (:func:`energy_peak`).
    """
    found: list[BranchState] = []
    barriers = []
    for branch in diagram.branches:
        path = branch.path
        along = []
        for zero in zeros_of_moment(problem, path):
            parity = int(path.stability_parity[min(zero.interval, len(path) - 1)])
            result = configuration(zero.x, zero.theta)
            where = "the folding path" if branch.origin is None else f"branch {branch.id}"
            state = State(model, float(result.path.energy_bar[0]),
                          path_stability(zero, parity, branch.origin is None), stability_basis, (),
                          state_shape(result), result,
                          (f"{model.value} model: zero of the moment on {where} at theta = {zero.theta:.6f} rad "
                           f"(dM/dtheta = {zero.dM_dtheta:.4g})",))
            along.append(BranchState(state, branch.id, zero.s))
        along.sort(key=lambda b: b.s)
        for a, b in zip(along, along[1:]):
            peak = energy_peak(path, a.s, b.s)
            barriers.append((a, b, peak - a.state.energy_bar, peak))
            barriers.append((b, a, peak - b.state.energy_bar, peak))
        found += along
    return found, barriers
