"""A state followed in the natural side curvature ``c``: its family, and where it folds.

Contract: an unloaded state of the symmetric rod model solves ``R(x, theta; c) = 0,
M_bar(x, theta; c) = 0`` in ``(x, theta)`` (the quarter-ring problem plus a free
bending angle at zero moment). :class:`RodStateFamilyProblem` is that system as a
continuation problem in ``c`` (the polygon's side curvature, every other parameter
fixed), and :func:`follow_state_in_curvature` follows it with the package's
pseudo-arclength engine, through folds in ``c`` (where two states meet and vanish; the
extended system's Jacobian is singular where ``dM/dtheta = 0``, so the free ring's
stability changes there, SPEC 8). The ``c``-derivative of the residual is a central
difference of two quarter problems (the mesh of RK4 steps is held fixed along the
family, so that the residual is smooth in ``c``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..continuation import (
    Branch,
    ContinuationSettings,
    Evaluation,
    SpecialPointKind,
    continue_branch,
)
from ..geometry import PolygonRing, admissible_curvature_range
from ..rod.model import QuarterRodProblem
from ..rod.options import RodOptions

__all__ = ["CurvatureFold", "RodStateFamilyProblem", "StateFamily", "follow_state_in_curvature"]

#: Step of the central difference in ``c`` of the residual.
CURVATURE_STEP = 1e-6


class RodStateFamilyProblem:
    """``[R(x, theta; c), M_bar(x, theta; c)] = 0`` in ``y = (x, theta)``, parameter ``c``.

    Parameters
    ----------
    ring
        A polygon ring (the template: every parameter but ``curvature`` is kept).
    alpha, beta
        ``EI1 / GJ``, ``EI2 / GJ``.
    c_range
        The curvatures the family will visit: the RK4 step counts are the largest the
        quarter problem would use over it.

    Observables: ``[U_bar, theta]``.
    """

    def __init__(self, ring: PolygonRing, alpha: float, beta: float, c_range: tuple[float, float],
                 options: RodOptions = RodOptions()):
        self.ring, self.alpha, self.beta, self.options = ring, float(alpha), float(beta), options
        ends = [QuarterRodProblem(replace(ring, curvature=float(c)), alpha, beta, options) for c in c_range]
        self.nsteps = np.maximum(ends[0].nsteps, ends[1].nsteps)
        self.n = ends[0].size
        self.c_bounds = admissible_curvature_range(ring.sides, ring.size)
        self._cache: dict[float, QuarterRodProblem] = {}

    def quarter(self, c: float) -> QuarterRodProblem:
        problem = self._cache.get(c)
        if problem is None:
            problem = QuarterRodProblem(replace(self.ring, curvature=float(c)), self.alpha, self.beta, self.options)
            problem.nsteps = self.nsteps.copy()
            if len(self._cache) > 8:
                self._cache.clear()
            self._cache[c] = problem
        return problem

    def _system(self, y: np.ndarray, c: float):
        ev = self.quarter(c).evaluate(y[:-1], float(y[-1]))
        residual = np.append(ev.residual, ev.observables[0])
        return ev, residual

    def evaluate(self, y: np.ndarray, c: float) -> Evaluation:
        n = self.n
        lo, hi = self.c_bounds
        if not lo <= c <= hi:  # a predictor beyond the admissible range: not a usable point
            nan = np.full(n + 1, np.nan)
            return Evaluation(nan, np.full((n + 1, n + 1), np.nan), nan, np.full(2, np.nan),
                              np.full((2, n + 1), np.nan), np.full(2, np.nan))
        ev, residual = self._system(y, c)
        J = np.empty((n + 1, n + 1))
        J[:n, :n] = ev.jac_x
        J[:n, n] = ev.jac_lam
        J[n, :n] = ev.observables_x[0]
        J[n, n] = ev.observables_lam[0]
        h = CURVATURE_STEP
        c_p, c_m = min(c + h, hi), max(c - h, lo)  # one-sided at the range's ends
        ev_p, r_p = self._system(y, c_p)
        ev_m, r_m = self._system(y, c_m)
        jac_c = (r_p - r_m) / (c_p - c_m)
        observables = np.array([ev.observables[1], y[-1]])
        obs_y = np.zeros((2, n + 1))
        obs_y[0, :n] = ev.observables_x[1]
        obs_y[0, n] = ev.observables_lam[1]
        obs_y[1, n] = 1.0
        obs_c = np.array([(ev_p.observables[1] - ev_m.observables[1]) / (c_p - c_m), 0.0])
        return Evaluation(residual, J, jac_c, observables, obs_y, obs_c)


@dataclass(frozen=True)
class CurvatureFold:
    """A fold of a state family in ``c``: two states meet there and vanish beyond it."""

    curvature: float
    energy_bar: float
    theta: float


@dataclass(frozen=True)
class StateFamily:
    """A state followed in ``c``: the points (``curvature``, ``energy_bar``, ``theta``), its folds, why it ended."""

    curvature: np.ndarray
    energy_bar: np.ndarray
    theta: np.ndarray
    folds: tuple[CurvatureFold, ...]
    branch: Branch
    message: str


def follow_state_in_curvature(ring: PolygonRing, alpha: float, beta: float, x: np.ndarray, theta: float,
                              c_end: float, *, settings: ContinuationSettings | None = None,
                              options: RodOptions = RodOptions()) -> StateFamily:
    """Follow the rod state ``(x, theta)`` of ``ring`` from its curvature to ``c_end``.

    ``c_end`` is clipped to the polygon's admissible range. Returns the family as far as
    it converged, with its folds in ``c`` (turning points of the branch in ``c``).
    """
    lo, hi = admissible_curvature_range(ring.sides, ring.size)
    c0 = float(ring.curvature)
    c_end = min(max(float(c_end), lo), hi)
    problem = RodStateFamilyProblem(ring, alpha, beta, (c0, c_end), options)
    settings = settings or ContinuationSettings(max_lam_step=0.05, max_step=0.2)
    y0 = np.append(np.asarray(x, dtype=float), float(theta))
    branch = continue_branch(problem, y0, c0, c_end, settings, parameter_name="c")
    folds = []
    for point in branch.special_points:
        if point.kind is SpecialPointKind.TURNING_POINT:
            i = point.index
            folds.append(CurvatureFold(float(point.lam), float(np.interp(point.s, branch.s[i:i + 2],
                                                                          branch.observables[i:i + 2, 0])),
                                       float(np.interp(point.s, branch.s[i:i + 2], branch.x[i:i + 2, -1]))))
    U = branch.observables[:, 0] if len(branch) else np.zeros(0)
    th = branch.x[:, -1] if len(branch) else np.zeros(0)
    return StateFamily(np.asarray(branch.lam), np.asarray(U), np.asarray(th), tuple(folds), branch, branch.message)
