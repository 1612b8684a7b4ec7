"""The unloaded whole ring as a discrete rod: equilibria, their stability, seeds (SPEC 5, 8).

Contract: :class:`FreeRingProblem` is the discrete ring of :mod:`ringfold.der.model` with
no loading: the rigid motions are removed by pinning the position of node 0 and the
quaternion of edge 0 at the values of a given configuration (at an equilibrium the
Hessian vanishes on the rigid motions, so it is positive definite on every complement of
them exactly when it is on this one). :func:`solve_state` finds an equilibrium from a
start by Newton's method with a backtracking line search, optionally *deflated*
(Farrell, Birkisson and Funke 2015) so that known equilibria repel the iterates and
another one is found; :func:`state_eigenvalues` gives the lowest eigenvalues of the
pinned Hessian scaled by the nodes' lengths, so that they converge under mesh
refinement. :func:`shifted_curvature_seed` builds the planar configurations whose
in-plane curvature is the natural one plus a constant (the multiply-covered loops and the
inverted ring), and :func:`configuration_from_curve` any configuration given as points
and frames along the arc length (a state of another model).

Normalized with ``R0`` (lengths) and ``GJ`` (energies), like :mod:`ringfold.der.model`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse
import scipy.sparse.linalg

from ..geometry import Ring
from ..rotations import quaternion_from_frame, quaternion_product
from . import _kernels as K
from .model import DiscreteRingProblem
from .options import DEROptions

__all__ = ["FreeRingProblem", "FreeSolution", "configuration_from_curve", "rigid_modes", "shifted_curvature_seed",
           "solve_state", "state_eigenvalues"]

#: The pinned DOFs: node 0's position and three of edge 0's four quaternion components (the
#: one largest in magnitude stays free: the pinned ones fix the rotation, the free one
#: lets the quaternion's norm settle where the gauge term balances the energy's pull).
PINNED_POSITION = np.arange(3)

#: Newton's tolerance on ``max |grad U|`` at 240 nodes (the residual's round-off floor,
#: ~1e-8 there, grows with the stretching stiffness per edge length, so the tolerance
#: used is ``TOLERANCE * N / 240`` on finer meshes), and on the update.
TOLERANCE = 1e-7
STEP_TOLERANCE = 1e-10

#: Newton takes full steps for its first ``FREE_STEPS`` iterations unless the residual's
#: 2-norm grows more than ``MERIT_GROWTH`` times; then it backtracks.
FREE_STEPS = 12
MERIT_GROWTH = 1e6

#: An eigenvector whose projection on the rigid motions exceeds this is a rigid mode.
RIGID_OVERLAP = 0.9

#: Shift of the shift-invert Lanczos iteration for the lowest eigenvalues (length metric),
#: lowered by factors of 4 until it lies below the whole spectrum.
EIGENVALUE_SHIFT = -20.0


class FreeRingProblem(DiscreteRingProblem):
    """The discrete ring without loading, rigid motions pinned at a configuration.

    Same parameters as :class:`~ringfold.der.model.DiscreteRingProblem` (self-contact is
    not modelled for free states: ``options.contact`` must be ``None``). The unknowns are
    every DOF but the six pinned ones (:data:`PINNED_POSITION` and three quaternion
    components of edge 0); :meth:`pin` sets them from a full configuration vector, by
    default the deployed ring's. ``evaluate(u, theta)`` ignores ``theta``; its moment
    observable is zero.
    """

    def __init__(self, ring: Ring, alpha: float, beta: float, stretch_stiffness: float,
                 options: DEROptions = DEROptions()):
        if getattr(options, "contact", None) is not None:
            raise ValueError("a free-ring state is computed without self-contact: DEROptions.contact must be None")
        super().__init__(ring, alpha, beta, stretch_stiffness, options)
        self._zero = np.zeros(K.BLOCK * self.N)
        self.pin(np.concatenate([self.Xbar, self.Qbar], axis=1).reshape(-1))

    def full_hessian(self, z: np.ndarray):
        """The sparse Hessian of the energy in all ``7 N`` unknowns at the full vector ``z``."""
        saved = (self.free_dofs, self.free_index, self.size, self._jt, getattr(self, "_pattern", None))
        every = np.arange(K.BLOCK * self.N)
        self.free_dofs, self.free_index, self.size = every, every.astype(np.int64), len(every)
        self._jt, self._pattern = np.empty(len(every)), None
        try:
            return self.evaluate(z, 0.0).jac_x.tocsc()
        finally:
            self.free_dofs, self.free_index, self.size, self._jt, self._pattern = saved

    def pin(self, z: np.ndarray) -> np.ndarray:
        """Pin the rigid motions at the full configuration ``z`` (length ``7 N``); return its free part."""
        z = np.asarray(z, dtype=float)
        self._pinned = z.copy()
        largest = int(np.argmax(np.abs(z[3:7])))
        fixed = np.concatenate([PINNED_POSITION, [3 + k for k in range(4) if k != largest]])
        if not np.array_equal(getattr(self, "fixed", None), fixed):
            self.fixed = fixed
            free = np.ones(K.BLOCK * self.N, dtype=bool)
            free[fixed] = False
            self.free_dofs = np.flatnonzero(free)
            self.free_index = np.full(K.BLOCK * self.N, -1, dtype=np.int64)
            self.free_index[self.free_dofs] = np.arange(len(self.free_dofs))
            self.size = len(self.free_dofs)
            self._jt = np.empty(self.size)
            self._canonical_dofs = self.free_dofs.copy()
            self._pattern = None
        return z[self.free_dofs].copy()

    def prescribed(self, theta: float = 0.0):
        return self._pinned.copy(), self._zero, self._zero

    def wrap_sign_of(self, Q: np.ndarray) -> float:
        """The sign with which the quaternion chain ``Q`` (one per edge, continuous) closes,
        relative to this ring's: +1 when ``Q`` is in the ring's class (reachable), -1 when
        it is not (SPEC 8: its frames turn an even number of times more or less)."""
        return float(np.sign(Q[-1] @ Q[0]) * np.sign(self.Qbar[-1] @ self.Qbar[0]))


@dataclass(frozen=True)
class FreeSolution:
    """What :func:`solve_state` found.

    ``converged``: ``max |grad U|`` below the tolerance; ``u`` the unknowns (the free part; block
    0 as pinned); ``residual`` ``max |grad U|``; ``iterations``; ``energy_bar`` ``U R0 /
    GJ`` (bending, twisting and stretching); ``message`` why it stopped.
    """

    converged: bool
    u: np.ndarray
    residual: float
    iterations: int
    energy_bar: float
    message: str


def _deflation_factor(u: np.ndarray, y: np.ndarray, known: list[np.ndarray], power: float, shift: float) -> float:
    """``1 - g.y / m`` of the deflated Newton step ``y / (1 - g.y / m)`` (``m = prod_i
    (|u - u_i|^-p + shift)``, ``g`` its gradient, ``y`` the undeflated step)."""
    gy_over_m = 0.0
    for ui in known:
        e = u - ui
        r2 = float(e @ e)
        if r2 == 0.0:
            return math.inf
        rp = r2 ** (-0.5 * power)
        gy_over_m += -power * rp / r2 * float(e @ y) / (rp + shift)
    return 1.0 - gy_over_m


def solve_state(problem: FreeRingProblem, u0: np.ndarray, *, known: list[np.ndarray] = (), max_iterations: int = 60,
                tolerance: float | None = None, deflation_power: float = 2.0, deflation_shift: float = 1.0) -> FreeSolution:
    """An equilibrium of the free ring from ``u0`` by (deflated) Newton with backtracking.

    ``known`` equilibria (free parts of the same pinning) repel the iterates: the step is
    the Newton step divided by the deflation factor, so Newton cannot converge to them.
    The first :data:`FREE_STEPS` steps are full unless the residual grows more than
    :data:`MERIT_GROWTH` times; a step is otherwise halved (up to 11 times) until
    ``|grad U|`` decreases. It stops at ``tolerance`` or when the step falls below
    :data:`STEP_TOLERANCE` with a small residual.
    """
    if tolerance is None:
        tolerance = TOLERANCE * max(1.0, problem.N / 240.0)
    u = np.array(u0, dtype=float)
    known = list(known)
    ev = problem.evaluate(u, 0.0)
    r = float(np.max(np.abs(ev.residual)))
    merit = float(np.linalg.norm(ev.residual))
    for it in range(1, max_iterations + 1):
        if not np.isfinite(r):
            return FreeSolution(False, u, r, it, math.nan, "the energy is not finite at the iterate")
        if r <= tolerance:
            return FreeSolution(True, u, r, it - 1, float(ev.observables[1]), "converged")
        try:
            # partial pivoting: the Hessian of a saddle is indefinite
            y = scipy.sparse.linalg.splu(ev.jac_x.tocsc(), permc_spec="NATURAL", diag_pivot_thresh=1.0).solve(
                -ev.residual)
        except RuntimeError:
            return FreeSolution(False, u, r, it, math.nan, "the Hessian is singular at the iterate")
        factor = _deflation_factor(u, y, known, deflation_power, deflation_shift) if known else 1.0
        if not np.isfinite(factor) or factor == 0.0:
            return FreeSolution(False, u, r, it, math.nan, "the iterate reached a known state")
        step = y / factor
        step_scale = 1.0
        # full steps while the residual does not grow much (the stiff stretching makes it
        # non-monotone near a solution), else backtracking on |R|, which the Newton
        # direction lowers
        allowed = merit * (MERIT_GROWTH if it <= FREE_STEPS else 1.0)
        for _ in range(12):
            trial = u + step_scale * step
            ev_t = problem.evaluate(trial, 0.0)
            merit_t = float(np.linalg.norm(ev_t.residual))
            if np.isfinite(merit_t) and merit_t < allowed:
                break
            step_scale *= 0.5
            allowed = merit
        else:
            return FreeSolution(False, u, r, it, math.nan, "no step along the Newton direction lowers the residual")
        u, ev, merit = trial, ev_t, merit_t
        r = float(np.max(np.abs(ev.residual)))
        if step_scale * float(np.max(np.abs(step))) <= STEP_TOLERANCE and r <= 100.0 * tolerance:
            return FreeSolution(True, u, r, it, float(ev.observables[1]), "converged (update below the step tolerance)")
    converged = r <= tolerance
    return FreeSolution(converged, u, r, max_iterations, float(ev.observables[1]) if converged else math.nan,
                        "converged" if converged else f"no convergence in {max_iterations} iterations "
                                                      f"(max |grad U| = {r:.3g})")


def rigid_modes(problem: FreeRingProblem, z: np.ndarray) -> np.ndarray:
    """The six infinitesimal rigid motions of the full configuration ``z``, as columns ``(7 N, 6)``.

    Translations move every node; a rotation ``omega`` moves node ``x`` by ``omega x x``
    and turns every quaternion ``q`` by ``(0, omega / 2) q`` (a turn in space).
    """
    Z = z.reshape(problem.N, K.BLOCK)
    X, Q = Z[:, :3], Z[:, 3:]
    V = np.zeros((problem.N, K.BLOCK, 6))
    for k in range(3):
        V[:, k, k] = 1.0
        omega = np.zeros(3)
        omega[k] = 1.0
        V[:, :3, 3 + k] = np.cross(omega, X)
        V[:, 3:, 3 + k] = quaternion_product(np.concatenate([[0.0], 0.5 * omega])[None, :], Q)
    return V.reshape(problem.N * K.BLOCK, 6)


def state_eigenvalues(problem: FreeRingProblem, u: np.ndarray, k: int = 4) -> np.ndarray:
    """The ``k`` lowest eigenvalues of the free ring's Hessian with the rigid motions removed,
    in the nodes' length metric.

    Eigenvalues of ``D^-1/2 H D^-1/2``, ``H`` the Hessian of ``U_bar`` in *all* the
    normalized unknowns (nothing pinned) and ``D`` the Voronoi length of each DOF's node: a
    smooth perturbation ``du(s)`` gives the Rayleigh quotient ``d2U / int |du|^2 ds``,
    independent of the mesh. At an equilibrium the six rigid motions (:func:`rigid_modes`)
    are zero modes; they are projected out of the iteration, so the values do not depend
    on where the ring sits or which DOFs a solver pinned. Positive: a strict local
    minimum. Deterministic (the Lanczos start vector is fixed).
    """
    z = problem.full_vector(u, 0.0)
    H = problem.full_hessian(z)
    lengths = np.repeat(problem.lvor, K.BLOCK)
    scale = scipy.sparse.diags(1.0 / np.sqrt(lengths))
    A = (scale @ H @ scale).tocsc()
    W, _ = np.linalg.qr(np.sqrt(lengths)[:, None] * rigid_modes(problem, z))
    n = A.shape[0]
    identity = scipy.sparse.identity(n, format="csc")
    shift = EIGENVALUE_SHIFT
    for _ in range(8):
        # below the whole spectrum A - shift I is positive definite: its LU without pivoting is
        # its LDL^T, with positive pivots only (Sylvester); a negative pivot: shift lower
        lu = scipy.sparse.linalg.splu((A - shift * identity).tocsc(), permc_spec="NATURAL", diag_pivot_thresh=0.0,
                                      options={"SymmetricMode": True})
        if np.all(lu.U.diagonal() > 0.0):
            break
        shift *= 4.0
    else:
        raise ValueError(f"the Hessian has eigenvalues below {shift:g} (length metric): not a state of this ring")
    def project(x):
        return x - W @ (W.T @ x)

    # the rigid motions are null vectors of A, so (A - shift I)^-1 keeps their span and its
    # complement: projected out, they never reach the Lanczos iteration (degenerate as they
    # are, it would find only some of them)
    op = scipy.sparse.linalg.LinearOperator((n, n), matvec=lambda x: project(lu.solve(project(x))), dtype=float)
    v0 = project(np.cos(np.arange(n) * 0.7) + 0.5)  # fixed: the same eigenvalues at every run
    vals, vecs = scipy.sparse.linalg.eigsh(A, k=min(k, n - 8), sigma=shift, OPinv=op, which="LM", tol=1e-10,
                                           v0=v0, maxiter=20000)
    physical = np.linalg.norm(W.T @ vecs, axis=0) <= RIGID_OVERLAP
    return np.sort(vals[physical])


def _rotation_about(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Quaternions ``(w, x, y, z)`` of rotations by ``angle`` (array) about the unit ``axis``."""
    half = 0.5 * np.asarray(angle, dtype=float)
    return np.concatenate([np.cos(half)[:, None], np.sin(half)[:, None] * axis[None, :]], axis=1)


def _closed_positions(ell: np.ndarray, tangents: np.ndarray, start: np.ndarray) -> np.ndarray:
    """Node positions from edge lengths and tangents, the closing gap spread along the ring."""
    steps = ell[:, None] * tangents
    gap = steps.sum(axis=0)
    steps = steps - ell[:, None] * gap[None, :] / ell.sum()
    return start[None, :] + np.vstack([np.zeros(3), np.cumsum(steps, axis=0)[:-1]])


def shifted_curvature_seed(problem: FreeRingProblem, extra_turns: int) -> tuple[np.ndarray, float]:
    """The planar configuration with in-plane curvature ``k1_0 + 2 pi extra_turns / L``.

    Every deployed edge frame turned about the ring's normal by the arc length to its
    midpoint times ``2 pi extra_turns / L``, positions rebuilt from the new tangents (the
    closing gap, zero when the shape closes by symmetry, spread along the ring). Turning
    number ``1 + extra_turns`` (``extra_turns = 2``: three loops; ``-2``: the inverted
    ring). Returns the full configuration vector and the closing gap (in ``R0``) before
    it was spread. With an odd ``extra_turns`` the quaternion chain closes with the other
    sign: such a state is not reachable by the ring (SPEC 8), and the seed says so by
    :meth:`FreeRingProblem.wrap_sign_of` = -1.
    """
    normal = _frames(problem.Qbar)[:, 0, :].mean(axis=0)  # rows of a frame: e1, e2, e3
    normal /= np.linalg.norm(normal)
    mid = np.cumsum(problem.ell) - 0.5 * problem.ell
    chi = 2.0 * math.pi * extra_turns * (mid - mid[0]) / problem.ell.sum()
    turn = _rotation_about(normal, chi)
    Q = quaternion_product(turn, problem.Qbar)
    tangents = _frames(Q)[:, 2, :]
    gap = float(np.linalg.norm((problem.ell[:, None] * tangents).sum(axis=0)))
    X = _closed_positions(problem.ell, tangents, problem.Xbar[0])
    return np.concatenate([X, Q], axis=1).reshape(-1), gap


def _frames(Q: np.ndarray) -> np.ndarray:
    from ..rotations import frames_from_quaternions

    return frames_from_quaternions(Q / np.linalg.norm(Q, axis=1)[:, None])


def configuration_from_curve(problem: FreeRingProblem, s: np.ndarray, points: np.ndarray, frames: np.ndarray,
                             s_offset: float = 0.0) -> tuple[np.ndarray, float]:
    """A full configuration vector of ``problem`` from points and frames along the ring.

    ``s`` (m, increasing, from the point at ``s_offset`` of the chain), ``points`` (m) and
    ``frames`` (columns ``d1, d2, d3``) sampled along the ring, e.g. a state of the rod
    model. Frames interpolated at the edge midpoints (linearly, then the nearest
    rotation), quaternions made continuous along the chain, positions built from node 0's
    (interpolated) along the edges' tangents (so that the strip is not stretched; the
    closing gap, of the order of the interpolation error, spread along the ring).
    Returns the vector and :meth:`FreeRingProblem.wrap_sign_of` of its chain.
    """
    ring = problem.ring
    L = ring.length
    R0 = ring.R0
    s = np.asarray(s, dtype=float)
    s_ext = np.concatenate([s, [s[0] + L]])
    P = np.concatenate([points, points[:1]], axis=0) / R0
    F = np.concatenate([frames, frames[:1]], axis=0)
    node_s = (problem.s_nodes[0] - s_offset - s[0]) % L + s[0]
    start = np.array([np.interp(node_s, s_ext, P[:, k]) for k in range(3)])
    mid_s = (problem.s_nodes + 0.5 * problem.ell * R0 - s_offset - s[0]) % L + s[0]
    Fm = np.stack([np.stack([np.interp(mid_s, s_ext, F[:, a, b]) for b in range(3)], axis=1) for a in range(3)],
                  axis=1)
    U_, _, Vt = np.linalg.svd(Fm)
    R = U_ @ Vt
    R[np.linalg.det(R) < 0] *= -1.0
    Q = quaternion_from_frame(np.swapaxes(R, 1, 2))  # frames have the directors as rows, the quaternion's matrix as columns
    for j in range(1, len(Q)):
        if Q[j] @ Q[j - 1] < 0:
            Q[j] = -Q[j]
    X = _closed_positions(problem.ell, _frames(Q)[:, 2, :], start)
    return np.concatenate([X, Q], axis=1).reshape(-1), problem.wrap_sign_of(Q)
