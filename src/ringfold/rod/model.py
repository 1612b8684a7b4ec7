"""Multi-segment Kirchhoff rod boundary-value problem of a symmetric quarter ring.

Contract: turn a ring with two mirror symmetries and a section stiffness into the
continuation problem ``R(X, theta) = 0`` of SPEC section 3, solved by multiple shooting
(one shooting interval per segment of constant natural curvature, RK4 with the
variational equations for the exact Jacobian of the discrete map), and rebuild states
along the quarter from a solution. Everything is normalized with ``R0`` and ``GJ``.

The quarter runs from the symmetric point ``S`` (on ``+E2``, tangent ``+E3``) to the
loading corner ``A`` (on ``+E3``, tangent ``-E2``). Unknowns: the 13 start values
``N1..3, k1..3, p1..3, q0..3`` of each of the ``m`` segments. Conditions: 13 boundary
conditions and ``13 (m - 1)`` joint conditions.

This module does not follow paths or interpret results (see :mod:`ringfold.fold`).
"""

from __future__ import annotations

import math

import numpy as np

from ..continuation import Evaluation
from ..geometry import Ring, SegmentKind
from . import _kernels as K
from .options import RodOptions, SymmetricEnd

__all__ = ["QuarterRodProblem", "RodOptions", "SymmetricEnd"]


class QuarterRodProblem:
    """The quarter-ring shooting problem, ``R(X, theta)`` (see module docstring).

    Parameters
    ----------
    ring
        A ring with two mirror symmetries (even-sided polygon or circle).
    alpha, beta
        Stiffness ratios ``EI1/GJ`` and ``EI2/GJ``.
    options
        :class:`RodOptions`.
    """

    def __init__(self, ring: Ring, alpha: float, beta: float, options: RodOptions = RodOptions()):
        segments = ring.quarter_segments()
        R0 = ring.R0
        self.ring = ring
        self.alpha = float(alpha)
        self.beta = float(beta)
        self.options = options
        self.lengths = np.array([s.length / R0 for s in segments])
        self.k10 = np.array([s.natural_curvatures[0] * R0 for s in segments])  # natural, in the energy
        self.k_assembled = np.array([s.curvature * R0 for s in segments])  # of the flat, closed ring
        self.kinds = tuple(s.kind for s in segments)
        steps = []
        for L, k in zip(self.lengths, np.maximum(np.abs(self.k10), np.abs(self.k_assembled))):
            n = max(math.ceil(L / options.max_step_length), math.ceil(abs(k) * L / options.max_step_turning))
            steps.append(max(options.min_steps, n) if L > 0 else 1)
        self.nsteps = np.array(steps, dtype=np.int64)
        self.m = len(segments)
        self.size = K.NSTATE * self.m
        self._bc = K.BC_FORCE_FREE if options.symmetric_end is SymmetricEnd.FORCE_FREE else K.BC_LITERAL
        n = self.size
        self._R = np.empty(n)
        self._J = np.empty((n, n))
        self._Jt = np.empty(n)
        self._obs = np.empty(2)
        self._dobs = np.empty((2, n))
        self.ring_length_bar = 4.0 * float(self.lengths.sum())

    # --- continuation protocol ----------------------------------------------------
    def evaluate(self, X: np.ndarray, theta: float) -> Evaluation:
        """Residual, Jacobians and observables ``[M_bar, U_bar]`` at ``(X, theta)``."""
        K.quarter_system(np.ascontiguousarray(X, dtype=float), float(theta), self.lengths, self.k10, self.nsteps,
                         self.alpha, self.beta, self._bc, self._R, self._J, self._Jt, self._obs, self._dobs)
        return Evaluation(self._R.copy(), self._J.copy(), self._Jt.copy(), self._obs.copy(), self._dobs.copy(),
                          np.zeros(2))

    def residual(self, X: np.ndarray, theta: float) -> np.ndarray:
        """The residual of :meth:`evaluate` alone (the same values bit for bit, a tenth of the cost).

        Its presence lets the continuation engine iterate its corrector on a reused
        factorisation (chord Newton) and evaluate the Jacobian once per accepted point.
        """
        R = np.empty(self.size)
        K.quarter_residual(X, float(theta), self.lengths, self.k10, self.nsteps, self.alpha, self.beta, self._bc, R)
        return R

    def chord_correct(self, xp: np.ndarray, theta_p: float, t: np.ndarray, u: np.ndarray, LU: np.ndarray,
                      piv: np.ndarray, tolerance: float, max_iterations: int, step_tolerance: float):
        """The engine's chord corrector iterated on :meth:`residual` in compiled code (see
        ``ringfold.continuation._chord_correct``): ``(converged, X, theta, iterations, residual calls)``."""
        return K.quarter_chord(np.ascontiguousarray(xp, dtype=float), float(theta_p), t, u, LU, piv, self.lengths,
                               self.k10, self.nsteps, self.alpha, self.beta, self._bc, float(tolerance),
                               int(max_iterations), float(step_tolerance))

    # --- helpers ------------------------------------------------------------------
    def deployed_guess(self) -> np.ndarray:
        """Start values of every segment for the flat, closed ring (``theta = 0``; an equilibrium
        when the ring is stress-free or, by symmetry, a prestressed circle)."""
        X = np.zeros(self.size)
        # S: on +E2 with tangent +E3 (frame = identity); heading psi measured from E3 towards -E2
        y, z = float(self.ring.symmetric_point[1] / self.ring.R0), 0.0
        psi = 0.0
        for j, (L, k) in enumerate(zip(self.lengths, self.k_assembled)):
            base = K.NSTATE * j
            X[base + K.IDX_K1] = k
            X[base + K.IDX_P2], X[base + K.IDX_P2 + 1] = y, z
            X[base + K.IDX_Q0], X[base + K.IDX_Q0 + 1] = math.cos(0.5 * psi), math.sin(0.5 * psi)
            # advance along the arc: tangent (dy, dz) = (-sin psi, cos psi)
            dpsi = k * L
            if abs(dpsi) < 1e-12:
                y -= L * math.sin(psi)
                z += L * math.cos(psi)
            else:
                y += (math.cos(psi + dpsi) - math.cos(psi)) / k
                z += (math.sin(psi + dpsi) - math.sin(psi)) / k
            psi += dpsi
        return X

    def states(self, X: np.ndarray) -> np.ndarray:
        """States ``(nodes, K.WIDTH)`` at every RK4 node of the quarter, segment after segment."""
        return self.states_many(X)[0]

    def states_many(self, Xs: np.ndarray) -> np.ndarray:
        """:meth:`states` of every row of ``Xs`` at once: ``(len(Xs), nodes, K.WIDTH)``."""
        Xs = np.ascontiguousarray(Xs, dtype=float).reshape(-1, self.size)
        return K.quarter_states_many(Xs, self.lengths, self.k10, self.nsteps, self.alpha, self.beta)

    def node_layout(self) -> tuple[np.ndarray, np.ndarray]:
        """Arc length from ``S`` (normalized) and segment index of every node of :meth:`states`."""
        s_nodes, seg_idx = [], []
        s0 = 0.0
        for j, (L, n) in enumerate(zip(self.lengths, self.nsteps)):
            s_nodes.append(s0 + np.linspace(0.0, L, n + 1))
            seg_idx.append(np.full(n + 1, j))
            s0 += L
        return np.concatenate(s_nodes), np.concatenate(seg_idx)

    @property
    def node_count(self) -> int:
        """Number of rows of :meth:`states`."""
        return int(np.sum(self.nsteps + 1))

    @property
    def side_segments(self) -> np.ndarray:
        """Indices of the quarter's segments that are polygon sides."""
        return np.array([j for j, k in enumerate(self.kinds) if k is SegmentKind.SIDE], dtype=int)
