"""Branch points, branch switching and bifurcation diagrams of ``R(x, lam) = 0`` (physics-free).

Contract: on top of the continuation engine (:mod:`ringfold.continuation`: a problem that
evaluates ``R``, ``R_x`` dense or scipy sparse, ``R_lam`` and optional observables), this
module

1. finds the *simple branch points* and the *folds* along any path (a :class:`Branch` of
   :func:`~ringfold.continuation.continue_branch` or of :func:`follow_branch`), locates
   them accurately and tells them apart (:func:`locate_special_points`);
2. computes the two directions of the branches that cross at a simple branch point
   (:class:`BifurcationDirections`);
3. follows a branch from a given point and tangent until ``lam`` leaves a range, the
   branch closes on itself, reaches a known point or a known branch, or a step budget is
   used (:func:`follow_branch`);
4. assembles all of it into a bifurcation diagram stored as data, without duplicate
   branches (:func:`bifurcation_diagram`, :class:`BifurcationDiagram`).

It knows no physics; it is tested on toy problems with known branch points. It does
not handle multiple branch points (kernel of ``[R_x R_lam]`` of dimension above 2, e.g.
two eigenvalues of ``R_x`` crossing zero together, as symmetric problems with degenerate
modes produce), Hopf points (no dynamics here), or branches that are not reachable by
switching from the start branch (isolas); stability beyond the parity of the engine's
``det(R_x)`` sign is for the models to compute.

Method
------
*Test function.* Along a curve with unit tangent ``t`` (oriented along the path) the
bordered Jacobian

    A = [ R_x    R_lam ]
        [ t_x^T  t_lam ]

is regular at regular points and at simple folds, and singular at branch points. By the
Schur complement, ``det A = det(R_x) (t_lam - t_x^T R_x^{-1} R_lam) = det(R_x) / t_lam``
on the curve (``R_x t_x = -R_lam t_lam``, ``|t| = 1``): the sign of ``det A`` is
``sign(det R_x) sign(t_lam)``, both recorded by the engine at every accepted point
(:func:`bordered_det_sign`). At a fold both factors change sign and ``det A`` does not;
at a simple branch point ``det A`` changes sign (Allgower & Georg 1990, sec. 8.1;
Seydel 2010, ch. 5). A sign change of ``det A`` between accepted
points is a branch point; a sign change of ``t_lam`` without one is a fold.

*Location.* Inside the bracket ``[a, b]`` of accepted points the curve is parameterized
by ``sigma = n . (z - z_a)``, ``z = (x, lam)``, ``n = t_a``: the point at ``sigma`` is the
engine's corrector on the hyperplane ``n . z = n . z_a + sigma``, predicted by the cubic
Hermite piece of the bracket plus a polynomial correction through the points already
computed. For a branch point the scalar test function is the bordered-system one
(the bordering technique of Griewank & Reddien 1984; Govaerts 2000)

    [ A_n  b ] [ v ]   [ 0 ]
    [ c^T  0 ] [ g ] = [ 1 ],   A_n = [ R_x  R_lam ; n^T ],

with ``b``, ``c`` approximate left and right null vectors of ``A_n`` from two inverse
iterations at ``a``: ``g = det(A_n) / det(M)`` is smooth and changes sign where ``A_n``
(the corrector's own Jacobian) becomes singular, which on the curve happens exactly at
the branch point (``det A_n = det(R_x) (n . t) / t_lam`` with ``n . t > 0`` in the bracket).
For a fold the test function is ``t_lam``. The root in ``sigma`` is found by the
Anderson-Björck variant of regula falsi to ``BranchingSettings.location_tolerance``.

*Directions (the algebraic bifurcation equation).* At the located point the same bordered
matrix gives the right null vector ``v`` of ``A_n``, its left null vector ``(psi, 0)`` and a
second vector ``u`` of the kernel of ``[R_x R_lam]`` (``M (u, gamma) = (e_n, 0)``): the
kernel is ``span(v, u)``, orthonormalized to ``(phi_1, phi_2)``, with no dense SVD, so the
same three solves serve sparse problems. Branches through the point leave it along
``alpha phi_1 + beta phi_2`` with (Keller 1977; Allgower & Georg 1990, sec. 8.1; Seydel
2010, ch. 5)

    a11 alpha^2 + 2 a12 alpha beta + a22 beta^2 = 0,   a_jk = psi^T R''[phi_j, phi_k],

``R'' = `` the second derivative of ``R`` in ``z``, here by central differences of the
Jacobian ``[R_x R_lam]`` along ``phi_j`` (four evaluations). A simple branch point has a
positive discriminant ``a12^2 - a11 a22``: two real directions, one of which is the path's
own tangent (which one is decided by the path's interpolated tangent).

*Switching and following.* From the branch point a predictor ``z* +- h d`` along each new
direction ``d`` (``h = BranchingSettings.switch_step``) and the pseudo-arclength corrector
on the hyperplane orthogonal to ``d`` put the first point on the new branch (Keller's
method); the branch is then followed with the engine's corrector and step control, the
steps growing from ``h`` (small, so that a fold of the new branch close to the branch
point lies between recorded points and is found). The branch ends where ``lam`` leaves
``[lam_min, lam_max]`` (landing exactly on the bound), when it returns to its own start
(a closed loop), when it passes through a known point (a located branch point) or lands
on a known branch, or when the step budget is used.

*Duplicates.* Every simple branch point has four rays (``+-`` each direction). A stored
branch covers the rays it leaves, enters or passes the point by; only uncovered rays are
followed. This recognises the start branch re-found from its own branch point, a branch
reached from two branch points (at the second, which is known, it goes on through or
ends; when the second is located on it later, its rays there are covered) and both
halves of a closed branch. As a safety net every new point is tested against the stored
branches (nearest cubic Hermite piece, then the corrector onto that branch), so a branch
reached through an unforeseen junction is not stored twice. "Passes through a known
point" is decided from two corrected points of the branch on either side of it (the
hyperplane through a branch point itself cuts the other branch there too).

References
----------
E. L. Allgower, K. Georg, *Numerical Continuation Methods: An Introduction*, Springer
1990, ch. 8 (bifurcation, test functions, the bifurcation equation).
H. B. Keller, "Numerical solution of bifurcation and nonlinear eigenvalue problems", in
*Applications of Bifurcation Theory*, Academic Press 1977, pp. 359-384.
R. Seydel, *Practical Bifurcation and Stability Analysis*, 3rd ed., Springer 2010, ch. 5.
A. Griewank, G. Reddien, "Characterization and computation of generalized turning
points", SIAM J. Numer. Anal. 21 (1984) 176-185.
W. Govaerts, *Numerical Methods for Bifurcations of Dynamical Equilibria*, SIAM 2000.
N. Anderson, Å. Björck, "A new high order method of regula falsi type for computing a
root of an equation", BIT 13 (1973) 253-264.
"""

from __future__ import annotations

import enum
import math
import warnings
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg

from .continuation import (Branch, ContinuationProblem, ContinuationSettings, Evaluation, SpecialPoint,
                           SpecialPointKind, Status, correct, det_sign, tangent_and_det_sign)
from .interpolation import hermite

__all__ = [
    "BifurcationDiagram",
    "BifurcationDirections",
    "BranchEnd",
    "BranchPointNode",
    "BranchingSettings",
    "DiagramBranch",
    "DiagramStatus",
    "FollowedBranch",
    "PathPoint",
    "PointKind",
    "bifurcation_diagram",
    "bordered_det_sign",
    "follow_branch",
    "locate_special_points",
]


# --- kinds and outcomes -------------------------------------------------------------------

class PointKind(enum.Enum):
    """What a special point of a path is."""

    FOLD = "fold"                  # turning point in lam: t_lam changes sign, det of the bordered Jacobian does not
    BRANCH_POINT = "branch_point"  # simple branch point: the bordered Jacobian is singular, two branches cross
    END = "end"                    # where a stored branch ends (see BranchEnd)
    UNRESOLVED = "unresolved"      # a sign change of the test function that could not be confirmed or located

    @property
    def explanation(self) -> str:
        return {
            PointKind.FOLD: "a fold (turning point in the parameter)",
            PointKind.BRANCH_POINT: "a simple branch point (two branches cross)",
            PointKind.END: "an end of the branch",
            PointKind.UNRESOLVED: "a sign change of the branch-point test function that could not be located",
        }[self]


class BranchEnd(enum.Enum):
    """Why a followed branch ends (at either end of a stored branch)."""

    ORIGIN = "origin"                 # the branch starts at the point it was followed from
    LEFT_RANGE = "left_range"         # lam reached lam_min or lam_max (the end point lies on the bound)
    CLOSED = "closed"                 # it returned to its own start: a closed branch
    REACHED_KNOWN = "reached_known"   # it passed through a known point or landed on a known branch
    STEP_BUDGET = "step_budget"       # the step budget (ContinuationSettings.max_steps) was used
    FAILED = "failed"                 # the step size fell below ContinuationSettings.min_step

    @property
    def explanation(self) -> str:
        return {
            BranchEnd.ORIGIN: "starts at the point it was followed from",
            BranchEnd.LEFT_RANGE: "the parameter left its range",
            BranchEnd.CLOSED: "the branch closed on itself",
            BranchEnd.REACHED_KNOWN: "reached a known point or branch",
            BranchEnd.STEP_BUDGET: "the step budget was used",
            BranchEnd.FAILED: "the step size fell below its minimum",
        }[self]

    @property
    def natural(self) -> bool:
        """True for the ends that are answers rather than budgets or failures."""
        return self in (BranchEnd.ORIGIN, BranchEnd.LEFT_RANGE, BranchEnd.CLOSED, BranchEnd.REACHED_KNOWN)


class DiagramStatus(enum.Enum):
    """Outcome of :func:`bifurcation_diagram`."""

    COMPLETE = "complete"                  # every ray of every simple branch point found was followed
    BUDGET_EXHAUSTED = "budget_exhausted"  # max_branches or max_depth left rays unexplored
    START_FAILED = "start_failed"          # the start point did not converge

    @property
    def ok(self) -> bool:
        return self is DiagramStatus.COMPLETE

    @property
    def explanation(self) -> str:
        return {
            DiagramStatus.COMPLETE: "every branch through every simple branch point found was followed",
            DiagramStatus.BUDGET_EXHAUSTED: "the branch or depth budget left branches unexplored",
            DiagramStatus.START_FAILED: "the start point did not converge",
        }[self]


# --- settings -----------------------------------------------------------------------------

@dataclass(frozen=True)
class BranchingSettings:
    """Branch-point location, branch switching and the diagram's budgets.

    Lengths are in the ``(x, lam)`` metric of the continuation (the engine's own).

    Parameters
    ----------
    switch_step
        Distance of the first point of a new branch from its branch point (Keller's
        predictor); the steps then grow (at most doubling) under the engine's step
        control. Small, so that the predictor lands on the new branch and folds of the new
        branch close to the branch point are resolved; large compared with the branch
        point's location error, so that the corrector's Jacobian (whose smallest singular
        value grows like the distance from the branch point) is well conditioned there.
    location_tolerance
        Width in ``sigma`` (arclength-like, see the module docstring) below which a branch
        point or fold bracket counts as located.
    same_point_tolerance
        Two points closer than this are the same point (merging branch points found from
        different branches, "lies on a known branch", "passes through a known point"). It
        must exceed the accuracy of converged points (about ``cond(R_x) * tolerance``).
    difference_step
        Relative step of the central differences of the Jacobian for the bifurcation
        equation (error ``O(step^2)``).
    vertical_tolerance
        A branch direction with ``|t_lam|`` below this is vertical: the sign change of
        ``t_lam`` next to such a branch point is the branch point's own (the lam-extremum of a
        pitchfork's new branch), not a separate fold.
    max_branches
        Largest number of stored branches (the start branch included).
    max_depth
        Largest number of switches from the start branch to a stored branch.
    max_location_iterations
        Root-finder iterations per special point.
    """

    switch_step: float = 1e-3
    location_tolerance: float = 1e-10
    same_point_tolerance: float = 1e-6
    difference_step: float = 1e-5
    vertical_tolerance: float = 1e-6
    max_branches: int = 20
    max_depth: int = 3
    max_location_iterations: int = 60

    def __post_init__(self) -> None:
        for name in ("switch_step", "location_tolerance", "same_point_tolerance", "difference_step",
                     "vertical_tolerance"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"BranchingSettings.{name} must be a positive number, got {value!r}")
        for name, low in (("max_branches", 1), ("max_depth", 0), ("max_location_iterations", 1)):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < low:
                raise ValueError(f"BranchingSettings.{name} must be an integer >= {low}, got {value!r}")


# --- results ------------------------------------------------------------------------------

@dataclass(frozen=True)
class BifurcationDirections:
    """The two branches that cross at a simple branch point.

    Attributes
    ----------
    tangents : (2, n + 1) ndarray
        Unit tangents ``(t_x, t_lam)`` of the two branches at the point (each up to sign:
        the four rays are ``+-tangents[j]``); ``tangents[along_path]`` is oriented along the
        path the point was located on.
    along_path : int
        Row of the tangent of that path.
    coefficients : (float, float, float)
        ``(a11, a12, a22)`` of the bifurcation equation in ``null_basis``.
    discriminant : float
        ``(a12^2 - a11 a22) / (a11^2 + 2 a12^2 + a22^2)``: positive at a simple branch point.
    null_basis : (n + 1, 2) ndarray
        Orthonormal basis of the kernel of ``[R_x R_lam]`` at the point.
    left_null : (n,) ndarray
        Unit left null vector ``psi`` of ``[R_x R_lam]``.
    path_cosine : float
        ``|cos|`` of the angle between ``tangents[along_path]`` and the path's interpolated
        tangent (near 1 when the identification is clear).
    """

    tangents: np.ndarray
    along_path: int
    coefficients: tuple[float, float, float]
    discriminant: float
    null_basis: np.ndarray
    left_null: np.ndarray
    path_cosine: float

    @property
    def simple(self) -> bool:
        return self.discriminant > _SIMPLE_DISCRIMINANT

    @property
    def new(self) -> np.ndarray:
        """The tangent of the other branch (the one the path does not follow)."""
        return self.tangents[1 - self.along_path]

    @property
    def angle(self) -> float:
        """Angle (rad, in [0, pi/2]) between the two branches."""
        return float(math.acos(min(1.0, abs(float(self.tangents[0] @ self.tangents[1])))))


@dataclass(frozen=True)
class PathPoint:
    """A special point located on one path.

    Attributes
    ----------
    kind : PointKind
    index : int
        The point lies between path points ``index`` and ``index + 1`` (on point ``index``
        itself when ``error == 0``: a branch's end, or the branch point it starts from).
    s, lam : float
        Arclength along the path (linear in the bracket's ``sigma``) and parameter.
    x : (n,) ndarray
        The point.
    tangent : (n + 1,) ndarray
        The path's unit tangent there, oriented along the path.
    error : float
        Estimated location error in ``(x, lam)``: the distance between the two points of
        the final bracket, or how far the corrector moved the located point from its
        prediction if more (0 for recorded points). An estimate, not a bound: the test
        function's round-off near the point limits the location too.
    directions : BifurcationDirections or None
        For branch points.
    end : BranchEnd or None
        For ends.
    node : int or None
        The branch point's id in a :class:`BifurcationDiagram`.
    note : str
        What was unusual, if anything.
    """

    kind: PointKind
    index: int
    s: float
    lam: float
    x: np.ndarray
    tangent: np.ndarray
    error: float = 0.0
    directions: BifurcationDirections | None = None
    end: BranchEnd | None = None
    node: int | None = None
    note: str = ""

    @property
    def z(self) -> np.ndarray:
        """``(x, lam)`` as one vector."""
        return np.append(self.x, self.lam)


@dataclass(frozen=True)
class FollowedBranch:
    """What :func:`follow_branch` returns.

    Attributes
    ----------
    path : Branch
        The followed points, starting with the given point (index 0). Its
        ``special_points`` are empty: :func:`locate_special_points` finds them.
    end : BranchEnd
    message : str
        Why it ended, in words.
    reached_branch, reached_point : int or None
        Index into ``known_branches`` / ``known_points`` when ``end`` is ``REACHED_KNOWN``.
    """

    path: Branch
    end: BranchEnd
    message: str
    reached_branch: int | None = None
    reached_point: int | None = None

    @property
    def empty(self) -> bool:
        """True when no point beyond the start was accepted."""
        return len(self.path) <= 1


@dataclass(frozen=True)
class DiagramBranch:
    """One stored branch of a :class:`BifurcationDiagram`.

    Attributes
    ----------
    id : int
        Position in ``BifurcationDiagram.branches``.
    path : Branch
        The points, oriented from ``ends[0]`` to ``ends[1]``; its ``special_points`` hold
        the located folds and branch points (with the engine's kinds).
    origin : int or None
        The branch point (node id) it was switched from; ``None`` for the start branch.
    origin_index : int
        Index in ``path`` of that branch point (of the start point for the start branch).
    depth : int
        Switches from the start branch (0 for it).
    ends : (BranchEnd, BranchEnd)
        Why the branch ends at ``path[0]`` and at ``path[-1]``.
    special_points : tuple of PathPoint
        Folds, branch points and both ends, ordered along the path.
    messages : (str, str)
        The reasons for the two ends in words.
    """

    id: int
    path: Branch
    origin: int | None
    origin_index: int
    depth: int
    ends: tuple[BranchEnd, BranchEnd]
    special_points: tuple[PathPoint, ...]
    messages: tuple[str, str]

    def points_of(self, kind: PointKind) -> tuple[PathPoint, ...]:
        return tuple(p for p in self.special_points if p.kind is kind)

    @property
    def folds(self) -> tuple[PathPoint, ...]:
        return self.points_of(PointKind.FOLD)

    @property
    def branch_points(self) -> tuple[PathPoint, ...]:
        return self.points_of(PointKind.BRANCH_POINT)


@dataclass(frozen=True)
class BranchPointNode:
    """A branch point of a :class:`BifurcationDiagram` and the branches that meet there.

    Attributes
    ----------
    id : int
    lam : float
    x : (n,) ndarray
    directions : BifurcationDirections
        From its first location.
    rays : ((int | None, int | None), (int | None, int | None))
        ``rays[j] = (branch leaving along +directions.tangents[j], ... along -tangents[j])``:
        the id of the stored branch covering each of the four rays, ``None`` where none is
        stored (a budget stopped the search, or the point is not simple).
    depth : int
        Depth of the shallowest branch it lies on.
    error : float
        Location error bound (see :class:`PathPoint`).
    """

    id: int
    lam: float
    x: np.ndarray
    directions: BifurcationDirections
    rays: tuple[tuple[int | None, int | None], tuple[int | None, int | None]]
    depth: int
    error: float

    @property
    def simple(self) -> bool:
        return self.directions.simple

    @property
    def branches(self) -> tuple[int, ...]:
        """Ids of the stored branches through the point, increasing."""
        return tuple(sorted({b for pair in self.rays for b in pair if b is not None}))

    @property
    def z(self) -> np.ndarray:
        return np.append(self.x, self.lam)


@dataclass(frozen=True)
class BifurcationDiagram:
    """Branches, their special points and how they connect, as data.

    Attributes
    ----------
    branches : tuple of DiagramBranch
        No two of them cover the same part of a solution curve.
    branch_points : tuple of BranchPointNode
        Each physical branch point once, with the branches through it.
    lam_range : (float, float)
    status : DiagramStatus
    message : str
    notes : tuple of str
        Anything unusual met on the way (unconfirmed sign changes, failed branches).
    evaluations : int
        Evaluations of the problem.
    """

    branches: tuple[DiagramBranch, ...]
    branch_points: tuple[BranchPointNode, ...]
    lam_range: tuple[float, float]
    status: DiagramStatus
    message: str
    notes: tuple[str, ...] = ()
    evaluations: int = 0

    def connections(self) -> tuple[tuple[int, tuple[int, ...]], ...]:
        """``(branch point id, ids of the branches through it)`` for every branch point."""
        return tuple((node.id, node.branches) for node in self.branch_points)

    def folds(self) -> tuple[tuple[int, PathPoint], ...]:
        """``(branch id, fold)`` for every fold of every branch."""
        return tuple((b.id, p) for b in self.branches for p in b.folds)


#: Normalized discriminants below this mean the branch point is not simple (tangential
#: branches, or an isolated point when negative).
_SIMPLE_DISCRIMINANT = 1e-8


# --- the test function on recorded points ---------------------------------------------------

def bordered_det_sign(path: Branch) -> np.ndarray:
    """Sign of ``det [[R_x, R_lam], [t_x^T, t_lam]]`` at every point of a path (0 where unknown).

    On the curve, with ``t`` the unit tangent oriented along the path,
    ``det = det(R_x) (t_lam - t_x^T R_x^{-1} R_lam) = det(R_x) / t_lam`` (Schur complement,
    ``R_x t_x = -R_lam t_lam``, ``|t| = 1``), so its sign is ``sign(det R_x) sign(t_lam)``,
    two columns the continuation records anyway. It changes sign at simple branch points
    and not at simple folds. Zero where ``det_sign`` is 0 (an exactly singular point, such
    as the branch point a branch was switched from) or ``t_lam`` is exactly 0.
    """
    return (np.asarray(path.det_sign, dtype=int) * np.sign(path.tangent_lam).astype(int)).astype(int)


# --- linear algebra: bordered matrices, dense or sparse ------------------------------------

class _Bordered:
    """LU of ``[[J, C], [Rt, D]]`` with ``J`` (n x n) dense or scipy sparse and a few borders.

    Sparse: one ``splu`` of the bordered matrix (COLAMD ordering moves the dense border
    rows and columns last, so the fill stays that of ``J``); dense: LAPACK ``getrf``.
    """

    def __init__(self, J, C: np.ndarray, Rt: np.ndarray, D: np.ndarray):
        self.sparse = scipy.sparse.issparse(J)
        if self.sparse:
            M = scipy.sparse.bmat([[J, scipy.sparse.csc_matrix(C)],
                                   [scipy.sparse.csc_matrix(Rt), scipy.sparse.csc_matrix(D)]], format="csc")
            try:
                self._lu = scipy.sparse.linalg.splu(M)
            except RuntimeError as exc:  # exactly singular
                raise np.linalg.LinAlgError(str(exc)) from exc
        else:
            M = np.block([[np.asarray(J, dtype=float), C], [Rt, D]])
            with warnings.catch_warnings():
                warnings.simplefilter("error", scipy.linalg.LinAlgWarning)
                try:
                    self._lu = scipy.linalg.lu_factor(M)
                except (scipy.linalg.LinAlgWarning, ValueError) as exc:
                    raise np.linalg.LinAlgError(str(exc)) from exc

    def solve(self, rhs: np.ndarray, transposed: bool = False) -> np.ndarray:
        if self.sparse:
            out = self._lu.solve(np.asarray(rhs, dtype=float), trans="T" if transposed else "N")
        else:
            out = scipy.linalg.lu_solve(self._lu, rhs, trans=1 if transposed else 0)
        if not np.all(np.isfinite(out)):
            raise np.linalg.LinAlgError("non-finite solution of a bordered system")
        return out


def _corrector_matrix(ev: Evaluation, n: np.ndarray) -> _Bordered:
    """``A_n = [[R_x, R_lam], [n^T]]``: the pseudo-arclength corrector's Jacobian."""
    m = len(ev.residual)
    return _Bordered(ev.jac_x, np.asarray(ev.jac_lam, dtype=float).reshape(m, 1), n[:m].reshape(1, m),
                     np.array([[n[m]]]))


def _test_matrix(ev: Evaluation, n: np.ndarray, b: np.ndarray, c: np.ndarray) -> _Bordered:
    """``M = [[A_n, b], [c^T, 0]]`` with ``A_n`` the corrector's Jacobian (see the module docstring)."""
    m = len(ev.residual)
    C = np.column_stack([np.asarray(ev.jac_lam, dtype=float), b[:m]])
    Rt = np.vstack([n[:m], c[:m]])
    D = np.array([[n[m], b[m]], [c[m], 0.0]])
    return _Bordered(ev.jac_x, C, Rt, D)


def _singular_vectors(A: _Bordered, size: int, iterations: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Approximate right and left singular vectors of the smallest singular value of ``A``.

    Inverse iteration on ``A^T A`` (e.g. Golub & Van Loan, *Matrix Computations*): ``l = A^{-T} r``,
    ``r = A^{-1} l``; two or three sweeps suffice for bordering vectors. Seeded start.
    """
    r = np.random.default_rng(20240611).standard_normal(size)
    r /= np.linalg.norm(r)
    left = r
    for _ in range(iterations):
        left = A.solve(r, transposed=True)
        left /= np.linalg.norm(left)
        r = A.solve(left)
        r /= np.linalg.norm(r)
    return r, left


def _jac_ext_times(ev: Evaluation, u: np.ndarray) -> np.ndarray:
    """``[R_x R_lam] u``."""
    m = len(ev.residual)
    return np.asarray(ev.jac_x @ u[:m]).ravel() + np.asarray(ev.jac_lam, dtype=float) * u[m]


# --- points along a bracket -----------------------------------------------------------------

class _TrialFailed(Exception):
    """The corrector did not converge inside a bracket."""


def _z(x: np.ndarray, lam: float) -> np.ndarray:
    return np.append(np.asarray(x, dtype=float), float(lam))


class _Bracket:
    """The curve between two accepted points ``a`` and ``b``, parameterized by ``sigma = n . (z - z_a)``.

    ``n`` is ``a``'s unit tangent, oriented towards ``b``. A point at ``sigma`` is the
    engine's corrector on the hyperplane ``n . z = n . z_a + sigma``; its predictor is the
    bracket's cubic Hermite piece (exact in ``sigma``: its ``n``-component is linear) plus
    the quadratic interpolant of the deviations from it at the (up to three) nearest
    points already computed, so that points close to a branch point, where the corrector's
    Jacobian is nearly singular, are predicted far more accurately than their distance to
    the other branch.
    """

    def __init__(self, problem, za, ta, zb, tb, ev_a: Evaluation, ev_b: Evaluation | None,
                 settings: ContinuationSettings, counter: list[int]):
        self.problem, self.settings, self.counter = problem, settings, counter
        n = ta / np.linalg.norm(ta)
        self.n = n
        self.za, self.zb = za, zb
        self.sigma_b = float(n @ (zb - za))
        if not self.sigma_b > 0.0:
            raise _TrialFailed("the bracket is not traversed along the tangent of its start")
        ca, cb = float(n @ ta) / np.linalg.norm(ta), float(n @ tb) / np.linalg.norm(tb)
        if cb <= 0.05:
            raise _TrialFailed("the tangent turns by more than 87 degrees inside the bracket")
        self.ma = self.sigma_b * ta / np.linalg.norm(ta) / ca
        self.mb = self.sigma_b * tb / np.linalg.norm(tb) / cb
        self.scale = float(np.linalg.norm(zb - za))
        # (sigma, z, evaluation, deviation from the Hermite piece)
        self.trials: list[tuple[float, np.ndarray, Evaluation | None, np.ndarray]] = [
            (0.0, za, ev_a, np.zeros_like(za)), (self.sigma_b, zb, ev_b, np.zeros_like(zb))]
        #: distance the corrector moved each trial point from its prediction: near a branch
        #: point a large one means it may have landed on the other branch
        self.corrections: dict[float, float] = {}

    def hermite_point(self, sigma: float) -> np.ndarray:
        return hermite(self.za, self.zb, self.ma, self.mb, sigma / self.sigma_b)

    def hermite_tangent(self, sigma: float) -> np.ndarray:
        u = sigma / self.sigma_b
        # derivatives of the cubic Hermite basis functions (h00, h10, h01, h11)
        d00, d10, d01, d11 = 6 * u * u - 6 * u, 3 * u * u - 4 * u + 1, -6 * u * u + 6 * u, 3 * u * u - 2 * u
        t = d00 * self.za + d10 * self.ma + d01 * self.zb + d11 * self.mb
        return t / np.linalg.norm(t)

    def predict(self, sigma: float) -> np.ndarray:
        nearest = sorted(self.trials, key=lambda tr: abs(tr[0] - sigma))[:3]
        correction = np.zeros_like(self.za)
        for i, (si, _, _, di) in enumerate(nearest):
            weight = 1.0
            for j, (sj, _, _, _) in enumerate(nearest):
                if j != i:
                    weight *= (sigma - sj) / (si - sj)
            correction = correction + weight * di
        return self.hermite_point(sigma) + correction

    def point(self, sigma: float) -> tuple[np.ndarray, Evaluation]:
        """The converged point at ``sigma`` with the evaluation there (cached)."""
        for s_, z_, ev_, _ in self.trials:
            if s_ == sigma and ev_ is not None:
                return z_, ev_
        if sigma == self.sigma_b:  # the end point itself, not yet evaluated
            ev = self.problem.evaluate(self.zb[:-1], float(self.zb[-1]))
            self.counter[0] += 1
            self.trials[1] = (self.sigma_b, self.zb, ev, self.trials[1][3])
            return self.zb, ev
        pred = self.predict(sigma)
        m = len(pred) - 1
        out = correct(self.problem, pred[:m], float(pred[m]), (self.n[:m], float(self.n[m])), self.settings,
                      tolerance=0.01 * self.settings.tolerance, max_iterations=2 * self.settings.max_iterations,
                      counter=self.counter)
        if not out.converged:
            raise _TrialFailed(f"corrector failed at sigma = {sigma:.3e}: {out.reason}")
        z = _z(out.x, out.lam)
        if np.linalg.norm(z - pred) > 0.25 * self.scale:
            raise _TrialFailed(f"corrector left the bracket at sigma = {sigma:.3e}")
        ev = self.problem.evaluate(out.x, out.lam)  # at the converged point itself
        self.counter[0] += 1
        self.trials.append((sigma, z, ev, z - self.hermite_point(sigma)))
        self.corrections[sigma] = float(np.linalg.norm(z - pred))
        return z, ev

    def point_near(self, sigma: float) -> np.ndarray:
        """The computed point closest to ``sigma``."""
        return min(self.trials, key=lambda tr: abs(tr[0] - sigma))[1]


def _bracketed_root(f: Callable[[float], float], a: float, fa: float, b: float, fb: float, xtol: float,
                    max_iterations: int) -> tuple[float, float, float, str]:
    """Root of ``f`` in ``[a, b]`` (``fa fb < 0``) by the Anderson-Björck regula falsi.

    Returns ``(root, lo, hi, note)`` with ``[lo, hi]`` the final bracket; ``note`` is empty
    on success. A failing evaluation (:class:`_TrialFailed`) is retried once at the
    bracket's midpoint, then ends the search with the bracket reached so far.
    """
    x0, f0, x1, f1 = a, fa, b, fb
    stalled = 0
    for _ in range(max_iterations):
        if abs(x1 - x0) <= xtol:
            break
        width = abs(x1 - x0)
        x2 = x1 - f1 * (x1 - x0) / (f1 - f0)
        lo, hi = min(x0, x1), max(x0, x1)
        if stalled >= 3 or not (lo < x2 < hi):  # guard: bisect when regula falsi stalls
            x2, stalled = 0.5 * (x0 + x1), 0
        try:
            f2 = f(x2)
        except _TrialFailed:
            x2 = 0.5 * (x0 + x1)
            try:
                f2 = f(x2)
            except _TrialFailed as exc:
                return 0.5 * (x0 + x1), min(x0, x1), max(x0, x1), str(exc)
        if f2 == 0.0:
            return x2, x2, x2, ""
        if f2 * f1 < 0.0:
            x0, f0 = x1, f1
        else:  # x0 is kept: scale its value (Anderson-Björck)
            m = 1.0 - f2 / f1
            f0 *= m if m > 0.0 else 0.5
        x1, f1 = x2, f2
        stalled = stalled + 1 if abs(x1 - x0) > 0.5 * width else 0
    else:
        if abs(x1 - x0) > xtol:
            return x1, min(x0, x1), max(x0, x1), f"not located to {xtol:g} in {max_iterations} iterations"
    root = x1 - f1 * (x1 - x0) / (f1 - f0) if f1 != f0 else 0.5 * (x0 + x1)
    lo, hi = min(x0, x1), max(x0, x1)
    return min(max(root, lo), hi), lo, hi, ""


# --- branch points: location and the bifurcation equation ----------------------------------

def _bifurcation_directions(problem, z: np.ndarray, basis: np.ndarray, psi: np.ndarray, path_tangent: np.ndarray,
                            difference_step: float, counter: list[int]) -> BifurcationDirections:
    """Solve the algebraic bifurcation equation at ``z`` (see the module docstring)."""
    m = len(psi)
    h = difference_step * (1.0 + float(np.max(np.abs(z))))
    derivative = []  # D_j = d/de [R_x R_lam](z + e phi_j) at e = 0, as a function applied to vectors
    for j in range(2):
        plus = problem.evaluate(z[:m] + h * basis[:m, j], float(z[m] + h * basis[m, j]))
        minus = problem.evaluate(z[:m] - h * basis[:m, j], float(z[m] - h * basis[m, j]))
        counter[0] += 2
        derivative.append((plus, minus))

    def form(j: int, k: int) -> float:
        plus, minus = derivative[j]
        return float(psi @ (_jac_ext_times(plus, basis[:, k]) - _jac_ext_times(minus, basis[:, k]))) / (2.0 * h)

    a11, a22 = form(0, 0), form(1, 1)
    a12 = 0.5 * (form(0, 1) + form(1, 0))
    size = a11 * a11 + 2.0 * a12 * a12 + a22 * a22
    discriminant = (a12 * a12 - a11 * a22) / size if size > 0.0 else 0.0
    # a11 c^2 + 2 a12 c s + a22 s^2 = mean + rho cos(2 theta - phi) with c, s = cos, sin theta
    mean = 0.5 * (a11 + a22)
    rho = math.hypot(0.5 * (a11 - a22), a12)
    phi = math.atan2(a12, 0.5 * (a11 - a22))
    spread = math.acos(min(1.0, max(-1.0, -mean / rho))) if rho > 0.0 else 0.5 * math.pi
    thetas = (0.5 * (phi + spread), 0.5 * (phi - spread))
    tangents = np.array([math.cos(th) * basis[:, 0] + math.sin(th) * basis[:, 1] for th in thetas])
    tangents /= np.linalg.norm(tangents, axis=1)[:, None]
    cosines = tangents @ path_tangent / np.linalg.norm(path_tangent)
    along = int(np.argmax(np.abs(cosines)))
    if cosines[along] < 0.0:
        tangents[along] = -tangents[along]
    other = 1 - along
    # a convention for the other tangent: t_lam > 0, or its largest component > 0 when vertical
    lead = tangents[other, -1] if tangents[other, -1] != 0.0 else tangents[other][np.argmax(np.abs(tangents[other]))]
    if lead < 0.0:
        tangents[other] = -tangents[other]
    return BifurcationDirections(tangents=tangents, along_path=along, coefficients=(a11, a12, a22),
                                 discriminant=float(discriminant), null_basis=basis, left_null=psi,
                                 path_cosine=float(abs(cosines[along])))


def _locate_branch_point(problem, path: Branch, i: int, j: int, settings: ContinuationSettings,
                         branching: BranchingSettings, counter: list[int]) -> PathPoint:
    """Locate the branch point bracketed by path points ``i < j`` (sign change of ``det A``)."""
    za, zb = _z(path.x[i], path.lam[i]), _z(path.x[j], path.lam[j])
    ta, tb = _z(path.tangent_x[i], path.tangent_lam[i]), _z(path.tangent_x[j], path.tangent_lam[j])
    mid_s = 0.5 * (path.s[i] + path.s[j])

    def unresolved(note: str, z=None) -> PathPoint:
        z = 0.5 * (za + zb) if z is None else z
        return PathPoint(PointKind.UNRESOLVED, i, float(mid_s), float(z[-1]), z[:-1],
                         (ta + tb) / np.linalg.norm(ta + tb), error=float(np.linalg.norm(zb - za)), note=note)

    try:
        ev_a = problem.evaluate(path.x[i], float(path.lam[i]))
        counter[0] += 1
        bracket = _Bracket(problem, za, ta, zb, tb, ev_a, None, settings, counter)
        n = bracket.n
        right, left = _singular_vectors(_corrector_matrix(ev_a, n), len(za))
        _, ev_b = bracket.point(bracket.sigma_b)

        def g_of(ev: Evaluation) -> float:
            rhs = np.zeros(len(za) + 1)
            rhs[-1] = 1.0
            return float(_test_matrix(ev, n, left, right).solve(rhs)[-1])

        ga, gb = g_of(ev_a), g_of(ev_b)
        if ga * gb > 0.0:  # the bordering vectors from a do not serve the whole bracket: take them from b
            right, left = _singular_vectors(_corrector_matrix(ev_b, n), len(za))
            ga, gb = g_of(ev_a), g_of(ev_b)
        if ga * gb > 0.0:
            return unresolved("the sign of det[R_x R_lam; t^T] changes between the points but the smooth test "
                              "function does not: an even number of singular points, or a wrong determinant sign")

        def g_at(sigma: float) -> float:
            try:
                _, ev = bracket.point(sigma)
                return g_of(ev)
            except np.linalg.LinAlgError as exc:
                raise _TrialFailed(f"singular test matrix at sigma = {sigma:.3e} ({exc})") from exc

        root, lo, hi, note = _bracketed_root(g_at, 0.0, ga, bracket.sigma_b, gb, branching.location_tolerance,
                                             branching.max_location_iterations)
        z_star, ev_star = bracket.point(root)
        error = float(np.linalg.norm(bracket.point_near(hi) - bracket.point_near(lo))) if hi > lo else 0.0
        error = max(error, bracket.corrections.get(root, 0.0))
        # null vectors of A_n at the located point from the same bordered matrix
        M = _test_matrix(ev_star, n, left, right)
        size = len(za)
        e_last = np.zeros(size + 1)
        e_last[-1] = 1.0
        v = M.solve(e_last)[:size]
        w = M.solve(e_last, transposed=True)[:size]
        e_border = np.zeros(size + 1)
        e_border[size - 1] = 1.0
        u = M.solve(e_border)[:size]
    except (_TrialFailed, np.linalg.LinAlgError) as exc:
        return unresolved(f"location failed: {exc}")
    basis, _ = np.linalg.qr(np.column_stack([v, u]))
    psi = w[:-1] / np.linalg.norm(w[:-1])
    path_tangent = bracket.hermite_tangent(root)
    directions = _bifurcation_directions(problem, z_star, basis, psi, path_tangent, branching.difference_step, counter)
    notes = [note] if note else []
    if not directions.simple:
        notes.append(f"not a simple branch point: discriminant {directions.discriminant:.2e}")
    if directions.path_cosine < 0.95:
        notes.append(f"the path's tangent matches neither branch direction well (|cos| = {directions.path_cosine:.3f})")
    s = float(path.s[i] + (path.s[j] - path.s[i]) * root / bracket.sigma_b)
    return PathPoint(PointKind.BRANCH_POINT, i, s, float(z_star[-1]), z_star[:-1],
                     directions.tangents[directions.along_path], error=error, directions=directions,
                     note="; ".join(notes))


def _locate_fold(problem, za, ta, zb, tb, index: int, s_a: float, s_b: float, settings: ContinuationSettings,
                 branching: BranchingSettings, counter: list[int], orientation: float = 1.0,
                 tl_b: float | None = None) -> PathPoint:
    """Locate a fold (root of ``t_lam``) between ``a`` and ``b``; ``ta``, ``tb`` point from ``a`` to ``b``.

    ``orientation`` is +1 when ``a`` comes first along the path, -1 when ``b`` does (the
    tangent reported is then flipped back to the path's direction); ``tl_b`` replaces the
    ``t_lam`` at ``b`` when ``b`` is a singular point whose tangent is known but not
    computable there.
    """
    m = len(za) - 1

    def unresolved(note: str) -> PathPoint:
        z = 0.5 * (za + zb)
        return PathPoint(PointKind.UNRESOLVED, index, 0.5 * (s_a + s_b), float(z[-1]), z[:-1], orientation * ta,
                         error=float(np.linalg.norm(zb - za)), note=note)

    try:
        ev_a = problem.evaluate(za[:m], float(za[m]))
        counter[0] += 1
        bracket = _Bracket(problem, za, ta, zb, tb, ev_a, None, settings, counter)
        n = bracket.n
        tangents: dict[float, np.ndarray] = {}

        def tl_at(sigma: float) -> float:
            _, ev = bracket.point(sigma)
            try:
                (tx, tl), _ = tangent_and_det_sign(ev, (n[:m], float(n[m])))
            except (np.linalg.LinAlgError, RuntimeError, ValueError) as exc:
                raise _TrialFailed(f"tangent failed at sigma = {sigma:.3e} ({exc})") from exc
            tangents[sigma] = np.append(tx, tl)
            return tl

        fa = tl_at(0.0)
        fb = tl_b * (1.0 if float(n @ tb) > 0 else -1.0) if tl_b is not None else tl_at(bracket.sigma_b)
        if fa * fb >= 0.0:
            return unresolved("t_lam does not change sign between the corrected bracket ends")
        root, lo, hi, note = _bracketed_root(tl_at, 0.0, fa, bracket.sigma_b, fb, branching.location_tolerance,
                                             branching.max_location_iterations)
        z_star, _ = bracket.point(root)
        if root not in tangents:
            tl_at(root)
    except _TrialFailed as exc:
        return unresolved(f"location failed: {exc}")
    error = float(np.linalg.norm(bracket.point_near(hi) - bracket.point_near(lo))) if hi > lo else 0.0
    tangent = orientation * tangents[root]
    s = s_a + (s_b - s_a) * root / bracket.sigma_b
    return PathPoint(PointKind.FOLD, index, float(s), float(z_star[-1]), z_star[:-1], tangent, error=error, note=note)


def locate_special_points(problem: ContinuationProblem, path: Branch,
                          settings: ContinuationSettings | None = None,
                          branching: BranchingSettings = BranchingSettings(), *,
                          counter: list[int] | None = None) -> tuple[PathPoint, ...]:
    """Find, locate and classify the folds and simple branch points along a path.

    Parameters
    ----------
    problem
        The problem the path solves.
    path
        Any followed path (:func:`~ringfold.continuation.continue_branch`,
        :func:`follow_branch`); tangents oriented along it. Points with ``det_sign == 0``
        are singular points known in advance (the branch point a branch starts from):
        they bracket no search.
    settings
        The corrector's tolerances (those the path was computed with; default
        ``ContinuationSettings()``).
    branching
        Location tolerance, difference step, vertical tolerance.
    counter
        One-element list, incremented per evaluation of the problem.

    Returns
    -------
    tuple of PathPoint
        Ordered along the path. Between accepted points ``i`` and ``i + 1``: a sign change
        of :func:`bordered_det_sign` is a branch point (located by the bordered test
        function, with its :class:`BifurcationDirections`), or ``UNRESOLVED`` when the
        smooth test function does not confirm it; a sign change of ``t_lam`` without one
        is a fold (located as the root of ``t_lam``). A ``t_lam`` sign change in a bracket
        that also holds a branch point belongs to the branch point when the path's direction
        there is vertical (``|t_lam| <= vertical_tolerance``, the pitchfork's lam-extremum),
        otherwise it is a separate fold located between the branch point and the bracket
        end where ``t_lam`` has the other sign. Two sign changes in one bracket cancel and
        are missed: the continuation's ``max_lam_step`` and ``max_tangent_angle`` bound that
        risk.
    """
    settings = settings or ContinuationSettings()
    counter = counter if counter is not None else [0]
    p = len(path)
    tau = bordered_det_sign(path)
    tl = np.asarray(path.tangent_lam, dtype=float)
    singular = np.asarray(path.det_sign) == 0
    found: list[PathPoint] = []
    Z = np.column_stack([path.x, path.lam]) if p else np.zeros((0, 1))
    T = np.column_stack([path.tangent_x, path.tangent_lam]) if p else np.zeros((0, 1))

    def fold_between(a: int, b: int, tl_b: float | None = None) -> PathPoint:
        """Fold between points a and b (either order); a is regular."""
        orientation = 1.0 if b > a else -1.0
        return _locate_fold(problem, Z[a], orientation * T[a], Z[b], orientation * T[b], min(a, b), float(path.s[a]),
                            float(path.s[b]), settings, branching, counter, orientation, tl_b)

    for i in range(p - 1):
        j = i + 1
        if singular[i] or singular[j]:
            continue
        fold = tl[i] * tl[j] < 0.0
        if tau[i] != 0 and tau[j] != 0 and tau[i] != tau[j]:
            bp = _locate_branch_point(problem, path, i, j, settings, branching, counter)
            found.append(bp)
            if fold and bp.kind is PointKind.BRANCH_POINT and abs(bp.tangent[-1]) > branching.vertical_tolerance:
                # a separate fold in the same bracket, on the side where t_lam differs from the branch's own
                side = i if tl[i] * bp.tangent[-1] < 0.0 else j
                zb = bp.z
                orient = 1.0 if side == i else -1.0
                fp = _locate_fold(problem, Z[side], orient * T[side], zb, orient * bp.tangent, i, float(path.s[side]),
                                  bp.s, settings, branching, counter, orient, tl_b=float(bp.tangent[-1]) * orient)
                found.append(replace(fp, index=i))
        elif fold:
            found.append(fold_between(i, j))
    # folds between a singular point and its neighbours (unless its own direction is vertical)
    for k in np.flatnonzero(singular):
        if abs(tl[k]) <= branching.vertical_tolerance:
            continue
        for nb in (k - 1, k + 1):
            if 0 <= nb < p and not singular[nb] and tl[nb] * tl[k] < 0.0:
                found.append(fold_between(int(nb), int(k), tl_b=float(tl[k]) * (1.0 if k > nb else -1.0)))
    return tuple(sorted(found, key=lambda q: q.s))


# --- following a branch -----------------------------------------------------------------------

class _Columns:
    """The columns of a :class:`Branch`, filled point by point."""

    def __init__(self) -> None:
        self.rows: list[tuple] = []

    def add(self, x, lam, s, tangent, det, iterations, residual_norm, ev: Evaluation | None) -> None:
        tx, tl = tangent
        obs = obs_ds = None
        if ev is not None and ev.observables is not None:
            obs = np.asarray(ev.observables, dtype=float).copy()
            obs_ds = np.asarray(ev.observables_x @ tx, dtype=float)
            if ev.observables_lam is not None:
                obs_ds = obs_ds + np.asarray(ev.observables_lam, dtype=float) * tl
        self.rows.append((np.array(x, dtype=float), float(lam), float(s), np.array(tx, dtype=float), float(tl),
                          int(det), int(iterations), float(residual_norm), obs, obs_ds))

    def __len__(self) -> int:
        return len(self.rows)

    def branch(self, n: int, status: Status, message: str, evaluations: int) -> Branch:
        return _branch_from_rows(self.rows, n, status, message, evaluations)


def _parity(det: np.ndarray) -> np.ndarray:
    """Sign changes of ``det`` since the first point, modulo 2, skipping exact zeros."""
    parity = np.zeros(len(det), dtype=int)
    current, previous = 0, 0
    for k, d in enumerate(det):
        if d != 0:
            if previous != 0 and d != previous:
                current ^= 1
            previous = d
        parity[k] = current
    return parity


def _branch_from_rows(rows, n, status, message, evaluations, special=()) -> Branch:
    p = len(rows)
    k = len(rows[0][8]) if p and rows[0][8] is not None else 0
    det = np.array([r[5] for r in rows], dtype=int)
    return Branch(
        lam=np.array([r[1] for r in rows]), s=np.array([r[2] for r in rows]),
        x=np.array([r[0] for r in rows]).reshape(p, n),
        tangent_x=np.array([r[3] for r in rows]).reshape(p, n), tangent_lam=np.array([r[4] for r in rows]),
        observables=np.array([r[8] for r in rows]).reshape(p, k) if k else np.zeros((p, 0)),
        observables_ds=np.array([r[9] for r in rows]).reshape(p, k) if k else np.zeros((p, 0)),
        det_sign=det, stability_parity=_parity(det),
        iterations=np.array([r[6] for r in rows], dtype=int), residual_norm=np.array([r[7] for r in rows]),
        special_points=list(special), status=status, message=message, evaluations=evaluations,
    )


def _rows_of(path: Branch, reverse: bool = False) -> list[tuple]:
    """A path's columns back as rows (reversed: tangents and derivatives along s flipped)."""
    sign = -1.0 if reverse else 1.0
    rows = []
    k = path.observables.shape[1]
    for q in range(len(path)):
        rows.append((path.x[q], path.lam[q], path.s[q], sign * path.tangent_x[q], sign * path.tangent_lam[q],
                     path.det_sign[q], path.iterations[q], path.residual_norm[q],
                     path.observables[q] if k else None, sign * path.observables_ds[q] if k else None))
    return rows[::-1] if reverse else rows


_STATUS_OF_END = {BranchEnd.ORIGIN: Status.COMPLETED, BranchEnd.LEFT_RANGE: Status.COMPLETED,
                  BranchEnd.CLOSED: Status.COMPLETED, BranchEnd.REACHED_KNOWN: Status.COMPLETED,
                  BranchEnd.STEP_BUDGET: Status.MAX_STEPS, BranchEnd.FAILED: Status.STEP_TOO_SMALL}


class _KnownPath:
    """A stored path prepared for "does this point lie on it" questions."""

    def __init__(self, path: Branch):
        self.path = path
        self.Z = np.column_stack([path.x, path.lam])
        self.T = np.column_stack([path.tangent_x, path.tangent_lam])
        self.s = np.asarray(path.s, dtype=float)

    def closest(self, q: np.ndarray, within: float = math.inf) -> tuple[float, np.ndarray, np.ndarray]:
        """Distance from ``q`` to the path's cubic Hermite interpolant, the closest point, its unit tangent
        (only exact when the distance is below ``within``)."""
        d = np.linalg.norm(self.Z - q, axis=1)
        k = int(np.argmin(d))
        best = (float(d[k]), self.Z[k], self.T[k])
        reach = max([float(self.s[a + 1] - self.s[a]) for a in (k - 1, k) if 0 <= a < len(self.Z) - 1], default=0.0)
        if d[k] > reach + within:  # no piece next to the nearest point comes within `within`
            return best
        for a in (k - 1, k):
            if 0 <= a < len(self.Z) - 1:
                dist, point, tangent = _closest_on_piece(self.Z[a], self.T[a], self.Z[a + 1], self.T[a + 1],
                                                         self.s[a + 1] - self.s[a], q)
                if dist < best[0]:
                    best = (dist, point, tangent)
        return best


def _closest_on_piece(za, ta, zb, tb, h, q) -> tuple[float, np.ndarray, np.ndarray]:
    """Closest point to ``q`` on the cubic Hermite piece between ``za`` and ``zb`` (slopes ``h t``).

    With ``H(u) - q = c0 + c1 u + c2 u^2 + c3 u^3`` (vectors), ``|H - q|^2`` is a polynomial of
    degree 6 in ``u``; its minimum on ``[0, 1]`` is at an end or at a real root of its
    derivative (degree 5). Returns the distance, the point and the unit tangent there.
    """
    h = h if h > 0 else float(np.linalg.norm(zb - za))
    ma, mb = h * ta, h * tb
    c = (za - q, ma, 3.0 * (zb - za) - 2.0 * ma - mb, 2.0 * (za - zb) + ma + mb)
    square = np.zeros(7)  # coefficients of |H - q|^2 in increasing powers
    for i in range(4):
        for k in range(4):
            square[i + k] += float(c[i] @ c[k])
    slope = np.arange(1, 7) * square[1:]
    candidates = [0.0, 1.0]
    if np.any(slope != 0.0):
        roots = np.roots(slope[::-1])
        candidates += [float(r.real) for r in roots if abs(r.imag) <= 1e-9 * max(1.0, abs(r)) and 0.0 < r.real < 1.0]
    values = [float(np.polyval(square[::-1], u)) for u in candidates]
    u = candidates[int(np.argmin(values))]
    point = hermite(za, zb, ma, mb, u)
    t = c[1] + 2.0 * c[2] * u + 3.0 * c[3] * u * u
    norm = float(np.linalg.norm(t))
    return float(np.linalg.norm(point - q)), point, (t / norm if norm > 0 else ta)


def _projected_onto(problem, point: np.ndarray, tangent: np.ndarray, target: np.ndarray,
                    settings: ContinuationSettings, counter: list[int]) -> np.ndarray | None:
    """The curve's point on the hyperplane through ``target`` orthogonal to ``tangent``,
    corrected from ``point`` (near the curve) moved onto that hyperplane; None if it fails."""
    m = len(point) - 1
    start = point + float((target - point) @ tangent) * tangent
    out = correct(problem, start[:m], float(start[m]), (tangent[:m], float(tangent[m])), settings, counter=counter)
    return _z(out.x, out.lam) if out.converged else None


def _passes_through(problem, near: np.ndarray, tangent: np.ndarray, p: np.ndarray, h: float, tol: float,
                    settings: ContinuationSettings, counter: list[int]) -> np.ndarray | None:
    """Does the curve through ``near`` (tangent ``tangent``) pass within ``tol`` of ``p``?

    The curve's points on the two hyperplanes ``tangent . (z - p) = +-eps`` are computed
    with the corrector (not the one through ``p``: at a branch point every hyperplane
    through it cuts the other branch there too, and the corrector's Jacobian is singular)
    and the distance from ``p`` to the cubic Hermite piece between them is measured; its
    interpolation error, ``eps (kappa eps)^3 / 384``, is negligible. ``eps = sqrt(tol)``
    (at most a quarter step) keeps the two points well apart from any other branch through
    ``p``. Returns the curve's unit tangent near ``p`` (oriented like ``tangent``), or None.
    """
    m = len(p) - 1
    eps = min(0.25 * h, max(math.sqrt(tol), 10.0 * tol))
    sides = []
    for offset in (-eps, eps):
        start = near + (offset - float((near - p) @ tangent)) * tangent
        out = correct(problem, start[:m], float(start[m]), (tangent[:m], float(tangent[m])), settings,
                      counter=counter)
        if not out.converged:
            return None
        try:
            (tx, tl), _ = tangent_and_det_sign(out.evaluation, (tangent[:m], float(tangent[m])))
        except (np.linalg.LinAlgError, RuntimeError, ValueError):
            return None
        sides.append((_z(out.x, out.lam), np.append(tx, tl)))
    (za, ta), (zb, tb) = sides
    chord = float(np.linalg.norm(zb - za))
    if not 0.5 * eps < chord < 4.0 * eps:  # the corrector jumped to another branch
        return None
    dist, _, through = _closest_on_piece(za, ta, zb, tb, chord, p)
    return through if dist <= tol else None


def _validated_range(lam_range, lam: float, name: str) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in lam_range)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} range must be two numbers (min, max), got {lam_range!r}") from exc
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ValueError(f"{name} range ({lo}, {hi}) must be finite with min < max")
    slack = 1e-12 * (1.0 + max(abs(lo), abs(hi)))
    if not (lo - slack <= lam <= hi + slack):
        raise ValueError(f"start {name} = {lam:.6g} is outside the range [{lo:.6g}, {hi:.6g}]")
    return lo, hi


def follow_branch(problem: ContinuationProblem, x: np.ndarray, lam: float, tangent, lam_range: tuple[float, float],
                  settings: ContinuationSettings | None = None,
                  branching: BranchingSettings = BranchingSettings(), *, first_step: float | None = None,
                  known_branches: Sequence[Branch] = (), known_points: Sequence[np.ndarray] = (),
                  singular_start: bool = False, parameter_name: str = "lam",
                  counter: list[int] | None = None) -> FollowedBranch:
    """Follow the solution curve from a converged point along a given tangent.

    The steps are the engine's (predictor along the tangent, pseudo-arclength corrector,
    step control by Newton iterations, tangent turning and ``max_lam_step``), so a branch
    followed here is resolved like one of :func:`~ringfold.continuation.continue_branch`.
    In addition, a step is refused when its chord leaves the tangent by more than
    ``2 max_tangent_angle`` (the corrector jumped to another branch).

    Parameters
    ----------
    problem
        Implements :class:`~ringfold.continuation.ContinuationProblem`.
    x, lam
        A converged point (a solution, or the branch point the branch leaves from).
    tangent
        Direction of travel: ``(t_x, t_lam)`` or an ``(n + 1,)`` vector; normalized here.
    lam_range
        ``(lam_min, lam_max)``: the branch ends where ``lam`` leaves it, on the bound.
    settings
        Step control and corrector tolerances (default ``ContinuationSettings()``).
    branching
        ``same_point_tolerance`` for the ends at known points and branches.
    first_step
        Length of the first step (default ``settings.initial_step``).
    known_branches
        Stored paths: the branch ends (``REACHED_KNOWN``) at its last point before one that
        lies on one of them (first point on one: the branch is empty, it is a known one).
    known_points
        ``(n + 1,)`` points ``(x, lam)``: the branch ends when it passes through one (it ends
        on the point, recorded with ``det_sign = 0``: known points are taken to be
        singular, like branch points).
    singular_start
        The start is a branch point: record ``det_sign = 0`` there.
    parameter_name
        How messages name the parameter.
    counter
        One-element list, incremented per evaluation.

    Returns
    -------
    FollowedBranch
        The path from the start, why it ended and what it reached. It ends ``CLOSED`` when
        it returns to its start (after having left it by more than two first steps).
    """
    settings = settings or ContinuationSettings()
    counter = counter if counter is not None else [0]
    x = np.array(x, dtype=float)
    lam = float(lam)
    n = len(x)
    lam_min, lam_max = _validated_range(lam_range, lam, parameter_name)
    t = np.asarray(tangent[0], dtype=float) if isinstance(tangent, tuple) else np.asarray(tangent, dtype=float)[:n]
    tl = float(tangent[1]) if isinstance(tangent, tuple) else float(np.asarray(tangent, dtype=float)[n])
    norm = math.sqrt(float(t @ t) + tl * tl)
    if not (math.isfinite(norm) and norm > 0):
        raise ValueError(f"the tangent must be a non-zero finite vector, got norm {norm!r}")
    tx, tl = t / norm, tl / norm
    first = settings.initial_step if first_step is None else float(first_step)
    cols = _Columns()
    ev0 = problem.evaluate(x, lam)
    counter[0] += 1
    r0 = float(np.max(np.abs(ev0.residual))) if len(ev0.residual) else 0.0
    cols.add(x, lam, 0.0, (tx, tl), 0 if singular_start else det_sign(ev0.jac_x), 0, r0, ev0)
    z_start = _z(x, lam)
    known = [_KnownPath(b) for b in known_branches if len(b)]
    known_index = [i for i, b in enumerate(known_branches) if len(b)]
    points = [np.asarray(p, dtype=float) for p in known_points]
    # a point (the start included) can be reached only once the branch has been away from it
    watch = [z_start] + points
    armed = [False] + [bool(np.linalg.norm(p - z_start) > 2.0 * first) for p in points]
    tol = branching.same_point_tolerance
    span = 1e-12 * (1.0 + max(abs(lam_min), abs(lam_max)))
    s = 0.0
    ds = first
    cos_limit = math.cos(2.0 * settings.max_tangent_angle)

    def finish(end: BranchEnd, message: str, reached_branch=None, reached_point=None) -> FollowedBranch:
        return FollowedBranch(cols.branch(n, _STATUS_OF_END[end], message, counter[0]), end, message,
                              reached_branch, reached_point)

    for _ in range(settings.max_steps):
        if (lam >= lam_max - span and tl > 0.0) or (lam <= lam_min + span and tl < 0.0):
            return finish(BranchEnd.LEFT_RANGE, f"at the bound {parameter_name} = {lam:.6g}, heading out of the range")
        if abs(tl) > 0:
            ds = min(ds, settings.max_lam_step / abs(tl))
        ds = min(ds, settings.max_step)
        while True:
            xp, lp = x + ds * tx, lam + ds * tl
            out = correct(problem, xp, lp, (tx, tl), settings, counter=counter)
            reason = out.reason
            if out.converged:
                (ntx, ntl), ndet = tangent_and_det_sign(out.evaluation, (tx, tl))
                angle = math.acos(min(1.0, max(-1.0, float(ntx @ tx + ntl * tl))))
                chord = np.append(out.x - x, out.lam - lam)
                chord_cos = float(chord @ np.append(tx, tl)) / max(float(np.linalg.norm(chord)), 1e-300)
                if abs(out.lam - lam) > 1.2 * settings.max_lam_step:
                    reason = f"the corrector moved {parameter_name} by {abs(out.lam - lam):.3g}"
                elif angle > 2.0 * settings.max_tangent_angle:
                    reason = f"tangent turned by {angle:.3f} rad"
                elif chord_cos < cos_limit:
                    reason = f"the corrector left the predicted direction by {math.acos(max(-1.0, chord_cos)):.3f} rad"
                else:
                    break
            ds *= 0.5
            if ds < settings.min_step:
                return finish(BranchEnd.FAILED, f"step size fell below {settings.min_step:g} near {parameter_name} = "
                                                f"{lam:.6g} (s = {s:.6g}); last failure: {reason}")
        z_old, t_old = _z(x, lam), np.append(tx, tl)
        z_new, t_new = _z(out.x, out.lam), np.append(ntx, ntl)
        h = float(np.linalg.norm(z_new - z_old))
        # the start (closing the branch) or a known point on this step
        for w, p in enumerate(watch):
            if not armed[w]:
                armed[w] = bool(np.linalg.norm(z_new - p) > 2.0 * first)
                continue
            if min(np.linalg.norm(p - z_old), np.linalg.norm(p - z_new)) > h:
                continue
            dist, near, near_t = _closest_on_piece(z_old, t_old, z_new, t_new, h, p)
            if dist > 0.25 * h or not (lam_min - span <= p[-1] <= lam_max + span):
                continue
            through = _passes_through(problem, near, near_t, p, h, tol, settings, counter)
            if through is not None:
                ev = problem.evaluate(p[:-1], float(p[-1]))
                counter[0] += 1
                cols.add(p[:-1], p[-1], s + float(np.linalg.norm(p - z_old)), (through[:-1], through[-1]), 0, 0,
                         float(np.max(np.abs(ev.residual))), ev)
                if w == 0:
                    return finish(BranchEnd.CLOSED, f"closed on its start at {parameter_name} = {p[-1]:.6g}")
                return finish(BranchEnd.REACHED_KNOWN, f"reached known point {w - 1} at {parameter_name} = "
                                                      f"{p[-1]:.6g}", reached_point=w - 1)
        # the end of the range
        # (a point within round-off of a bound is put on it too)
        bound = (lam_max if out.lam > lam and out.lam >= lam_max - span else
                 lam_min if out.lam < lam and out.lam <= lam_min + span else None)
        if bound is not None:
            f = (bound - lam) / (out.lam - lam)
            end = correct(problem, x + f * (out.x - x), bound, None, settings,
                          max_iterations=2 * settings.max_iterations, counter=counter)
            if not end.converged:  # retry from the last accepted point itself
                end = correct(problem, x, bound, None, settings, max_iterations=2 * settings.max_iterations,
                              counter=counter)
            if not end.converged:
                return finish(BranchEnd.FAILED, f"final solve at {parameter_name} = {bound:.6g} failed: {end.reason}")
            end_tangent, end_det = tangent_and_det_sign(end.evaluation, (tx, tl))
            z_end = _z(end.x, end.lam)
            cols.add(end.x, end.lam, s + float(np.linalg.norm(z_end - z_old)), end_tangent, end_det, end.iterations,
                     end.residual_norm, end.evaluation)
            return finish(BranchEnd.LEFT_RANGE, f"reached {parameter_name} = {bound:.6g}")
        # landed on a known branch?
        for q, kp in enumerate(known):
            within = 1e-3 * h + 10.0 * tol
            dist, near, near_t = kp.closest(z_new, within)
            if dist > within:
                continue
            y = _projected_onto(problem, near, near_t, z_new, settings, counter)
            if y is not None and np.linalg.norm(y - z_new) <= tol:
                return finish(BranchEnd.REACHED_KNOWN,
                              f"ran onto known branch {known_index[q]} near {parameter_name} = {out.lam:.6g}",
                              reached_branch=known_index[q])
        s += h
        cols.add(out.x, out.lam, s, (ntx, ntl), ndet, out.iterations, out.residual_norm, out.evaluation)
        x, lam, tx, tl = out.x, out.lam, ntx, ntl
        factor = (settings.target_iterations / max(out.iterations, 1)) ** 0.5
        if angle > settings.max_tangent_angle:
            factor = min(factor, settings.max_tangent_angle / angle)
        ds *= min(2.0, max(0.5, factor))
    return finish(BranchEnd.STEP_BUDGET, f"stopped after {settings.max_steps} steps at {parameter_name} = {lam:.6g}")


# --- the diagram --------------------------------------------------------------------------------

class _Node:
    """A branch point while the diagram is built (mutable rays)."""

    def __init__(self, id_: int, point: PathPoint, depth: int):
        self.id = id_
        self.point = point
        self.directions = point.directions
        self.rays: list[list[int | None]] = [[None, None], [None, None]]
        self.depth = depth

    @property
    def z(self) -> np.ndarray:
        return self.point.z

    def ray_of(self, direction: np.ndarray) -> tuple[int, int]:
        """``(j, side)`` of the ray closest to ``direction`` (side 0: ``+tangents[j]``, 1: ``-``)."""
        cosines = self.directions.tangents @ (direction / np.linalg.norm(direction))
        j = int(np.argmax(np.abs(cosines)))
        return j, (0 if cosines[j] > 0 else 1)

    def cover(self, j: int, side: int, branch: int) -> None:
        if self.rays[j][side] is None:
            self.rays[j][side] = branch

    def frozen(self) -> BranchPointNode:
        return BranchPointNode(self.id, self.point.lam, self.point.x, self.directions,
                               (tuple(self.rays[0]), tuple(self.rays[1])), self.depth, self.point.error)


def _joined(minus: FollowedBranch, plus: FollowedBranch, n: int) -> tuple[Branch, int]:
    """One path from the end of ``minus`` through the common start to the end of ``plus``, and
    the index of the start in it."""
    rows_minus = _rows_of(minus.path, reverse=True)[:-1]  # without the shared start
    total = float(minus.path.s[-1]) if len(minus.path) else 0.0
    rows = [(r[0], r[1], total - r[2], *r[3:]) for r in rows_minus]
    rows += [(r[0], r[1], total + r[2], *r[3:]) for r in _rows_of(plus.path)]
    ends = (minus.end, plus.end)
    status = Status.COMPLETED
    for e in ends:
        if _STATUS_OF_END[e] is not Status.COMPLETED:
            status = _STATUS_OF_END[e]
    message = f"backward: {minus.message}; forward: {plus.message}"
    return _branch_from_rows(rows, n, status, message, plus.path.evaluations), len(rows_minus)


def _chained(first: FollowedBranch, then: FollowedBranch, n: int) -> FollowedBranch:
    """``first`` continued by ``then``, which starts at ``first``'s last point."""
    offset = float(first.path.s[-1])
    rows = _rows_of(first.path) + [(r[0], r[1], offset + r[2], *r[3:]) for r in _rows_of(then.path)[1:]]
    path = _branch_from_rows(rows, n, then.path.status, then.message, then.path.evaluations)
    return FollowedBranch(path, then.end, then.message, then.reached_branch, then.reached_point)


def bifurcation_diagram(problem: ContinuationProblem, x0: np.ndarray, lam0: float, lam_range: tuple[float, float],
                        settings: ContinuationSettings | None = None,
                        branching: BranchingSettings = BranchingSettings(), *,
                        parameter_name: str = "lam") -> BifurcationDiagram:
    """Every branch reachable from a start point by switching at simple branch points.

    Parameters
    ----------
    problem
        Implements :class:`~ringfold.continuation.ContinuationProblem`.
    x0, lam0
        Start guess, corrected by Newton at fixed ``lam0``.
    lam_range
        ``(lam_min, lam_max)``: every branch is followed, in both directions, until ``lam``
        leaves it (or it closes, or reaches a known point or branch, or a budget ends it).
    settings
        Step control of the continuation (default ``ContinuationSettings()``; ``max_steps``
        is the budget of each direction of each branch).
    branching
        Location tolerances, switch step, ``max_branches`` and ``max_depth``.
    parameter_name
        How messages name the parameter.

    Returns
    -------
    BifurcationDiagram
        Branch 0 is the start branch through the start point; every further branch leaves
        a branch point of a shallower one (breadth first). Each branch point is stored once
        (points located from several branches within ``same_point_tolerance`` plus their
        location errors are merged) with the branch covering each of its four rays.

    Notes
    -----
    Algorithm: follow the start branch both ways (:func:`follow_branch`), locate its folds
    and branch points (:func:`locate_special_points`); then, breadth first, at each simple
    branch point follow every uncovered ray (both rays of a new direction become one
    branch through the point). A branch that reaches a known branch point goes on through
    it when the ray beyond is uncovered and ends there otherwise; it ends on a known
    branch. Then the special points of each new branch are located, its branch points
    merged with known ones, and the rays it covers marked. A ray is never followed twice,
    so no branch is stored twice, and the result does not depend on which of two branch
    points a branch was first reached from.
    """
    settings = settings or ContinuationSettings()
    lam_min, lam_max = _validated_range(lam_range, float(lam0), parameter_name)
    counter = [0]
    x0 = np.asarray(x0, dtype=float)
    n = len(x0)
    start = correct(problem, x0, float(lam0), None, settings, max_iterations=2 * settings.max_iterations,
                    counter=counter)
    if not start.converged:
        return BifurcationDiagram((), (), (lam_min, lam_max), DiagramStatus.START_FAILED,
                                  f"start point at {parameter_name} = {lam0} did not converge: {start.reason}",
                                  evaluations=counter[0])
    (tx, tl), _ = tangent_and_det_sign(start.evaluation, None)
    branches: list[DiagramBranch] = []
    nodes: list[_Node] = []
    notes: list[str] = []
    queue: deque[int] = deque()

    def node_points() -> list[np.ndarray]:
        return [nd.z for nd in nodes]

    def follow(x, lam, tangent, singular, extra: Sequence[Branch] = ()) -> FollowedBranch:
        return follow_branch(problem, x, lam, tangent, (lam_min, lam_max), settings, branching,
                             first_step=branching.switch_step if singular else None,
                             known_branches=[b.path for b in branches] + list(extra), known_points=node_points(),
                             singular_start=singular, parameter_name=parameter_name, counter=counter)

    def matching_node(point: PathPoint) -> _Node | None:
        for nd in nodes:
            if np.linalg.norm(nd.z - point.z) <= branching.same_point_tolerance + nd.point.error + point.error:
                return nd
        return None

    def store(backward: FollowedBranch | None, forward: FollowedBranch | None, origin: _Node | None,
              j: int | None, depth: int) -> int:
        """Store the branch made of the non-empty arms (``forward`` along ``+d_j``, ``backward``
        along ``-d_j`` from ``origin``; for the start branch along ``+-`` its tangent)."""
        bid = len(branches)
        if backward is not None and forward is not None:
            path, origin_index = _joined(backward, forward, n)
            arms = (backward, forward)
        else:
            arm = forward if forward is not None else backward
            path, origin_index = arm.path, 0
            arms = (None, arm)
        ends = (BranchEnd.ORIGIN if arms[0] is None else arms[0].end, arms[1].end)
        messages = ("starts at the point it was followed from" if arms[0] is None else arms[0].message,
                    arms[1].message)
        points: list[PathPoint] = []
        for pt in locate_special_points(problem, path, settings, branching, counter=counter):
            if pt.kind is PointKind.UNRESOLVED:
                notes.append(f"branch {bid}: {pt.note} (near {parameter_name} = {pt.lam:.6g})")
            elif pt.note:
                notes.append(f"branch {bid}: {pt.kind.value} at {parameter_name} = {pt.lam:.6g}: {pt.note}")
            if pt.kind is PointKind.BRANCH_POINT:
                nd = matching_node(pt)
                if nd is None:
                    nd = _Node(len(nodes), pt, depth)
                    nodes.append(nd)
                    if pt.directions.simple:
                        queue.append(nd.id)
                nd.depth = min(nd.depth, depth)
                jj, _ = nd.ray_of(pt.tangent)  # the branch passes through: both rays of its direction
                nd.cover(jj, 0, bid)
                nd.cover(jj, 1, bid)
                pt = replace(pt, node=nd.id)
            points.append(pt)
        # known branch points the branch was followed through (recorded with det_sign 0)
        for k in np.flatnonzero(np.asarray(path.det_sign) == 0):
            if k in (0, len(path) - 1) or (origin is not None and k == origin_index):
                continue
            z_k = np.append(path.x[k], path.lam[k])
            nd = min(nodes, key=lambda q: float(np.linalg.norm(q.z - z_k)), default=None)
            if nd is None or np.linalg.norm(nd.z - z_k) > branching.same_point_tolerance + nd.point.error:
                continue
            tangent_k = np.append(path.tangent_x[k], path.tangent_lam[k])
            jj, _ = nd.ray_of(tangent_k)
            nd.cover(jj, 0, bid)
            nd.cover(jj, 1, bid)
            points.append(PathPoint(PointKind.BRANCH_POINT, int(k), float(path.s[k]), nd.point.lam, nd.point.x,
                                    tangent_k, error=nd.point.error, directions=nd.directions, node=nd.id))
        if origin is not None:  # the rays it leaves its branch point by
            if forward is not None:
                origin.cover(j, 0, bid)
            if backward is not None:
                origin.cover(j, 1, bid)
            seed_tangent = np.append(path.tangent_x[origin_index], path.tangent_lam[origin_index])
            points.append(PathPoint(PointKind.BRANCH_POINT, origin_index, float(path.s[origin_index]),
                                    origin.point.lam, origin.point.x, seed_tangent, error=origin.point.error,
                                    directions=origin.directions, node=origin.id))
        # the ends, and the rays of the branch points they arrive at
        last = len(path) - 1
        for index, end, message, arm in ((0, ends[0], messages[0], arms[0]), (last, ends[1], messages[1], arms[1])):
            tangent = np.append(path.tangent_x[index], path.tangent_lam[index])
            points.append(PathPoint(PointKind.END, index, float(path.s[index]), float(path.lam[index]),
                                    path.x[index], tangent, end=end, note=message))
            if not end.natural:
                notes.append(f"branch {bid}: {message}")
            arrival = None
            if arm is not None and end is BranchEnd.CLOSED and origin is not None:
                arrival = origin
            elif arm is not None and end is BranchEnd.REACHED_KNOWN and arm.reached_point is not None:
                arrival = nodes[arm.reached_point]
            if arrival is not None:
                inward = -tangent if index == last else tangent  # from the branch point into the branch
                jj, side = arrival.ray_of(inward)
                arrival.cover(jj, side, bid)
        points.sort(key=lambda q: (q.s, q.kind is not PointKind.END))
        special = [SpecialPoint(SpecialPointKind.TURNING_POINT if q.kind is PointKind.FOLD
                                else SpecialPointKind.BRANCH_POINT, q.index, q.s, q.lam)
                   for q in points if q.kind in (PointKind.FOLD, PointKind.BRANCH_POINT)]
        path = replace(path, special_points=special, evaluations=counter[0])
        branches.append(DiagramBranch(bid, path, None if origin is None else origin.id, origin_index, depth, ends,
                                      tuple(points), messages))
        return bid

    def follow_through(origin: _Node, tangent, extra: Sequence[Branch]) -> FollowedBranch:
        """Follow from a branch point; at a known branch point reached on the way, go on
        through it when the ray beyond is unexplored (the branch is then stored whole, not
        split at every known point), marking both rays for the branch about to be stored."""
        arm = follow(origin.point.x, origin.point.lam, tangent, True, extra)
        while arm.end is BranchEnd.REACHED_KNOWN and arm.reached_point is not None:
            node = nodes[arm.reached_point]
            if node is origin:  # back where it started, through other branch points
                return replace(arm, end=BranchEnd.CLOSED, reached_point=None,
                               message=f"{arm.message}: closed on its start")
            t_end = np.append(arm.path.tangent_x[-1], arm.path.tangent_lam[-1])
            j_in, side_in = node.ray_of(-t_end)
            j_out, side_out = node.ray_of(t_end)
            if j_in != j_out or not node.directions.simple or node.rays[j_out][side_out] is not None:
                break
            upcoming = len(branches)
            node.cover(j_in, side_in, upcoming)
            node.cover(j_out, side_out, upcoming)
            d = node.directions.tangents[j_out] * (1.0 if side_out == 0 else -1.0)
            m = len(d) - 1
            onward = follow(node.point.x, node.point.lam, (d[:m], d[m]), True, list(extra) + [arm.path])
            if onward.empty:  # the ray beyond is a stored branch, this one's, or outside the range
                reached = onward.reached_branch
                node.rays[j_out][side_out] = None if reached is None else min(reached, upcoming)
                break
            arm = _chained(arm, onward, n)
        return arm

    def closed_on(arm: FollowedBranch, other: int) -> bool:
        """The arm's first point lies on the other arm of its own branch (known_branches index ``other``)."""
        return arm.empty and arm.reached_branch == other

    # the start branch, both ways
    forward = follow(start.x, start.lam, (tx, tl), False)
    backward = None
    if forward.end is not BranchEnd.CLOSED:
        backward = follow(start.x, start.lam, (-tx, -tl), False, extra=[forward.path])
        if backward.empty:
            backward = None
    store(backward, forward if not forward.empty or backward is None else None, None, None, 0)
    unexplored = 0
    failed_rays = 0
    while queue:
        nd = nodes[queue.popleft()]
        depth = nd.depth + 1
        for j in range(2):
            pending = [side for side in (0, 1) if nd.rays[j][side] is None]
            if not pending:
                continue
            if depth > branching.max_depth or len(branches) >= branching.max_branches:
                unexplored += len(pending)
                continue
            d = nd.directions.tangents[j]
            m = len(d) - 1
            arms: dict[int, FollowedBranch] = {}
            for side in pending:
                if nd.rays[j][side] is not None:  # covered by the other arm meanwhile (it closed)
                    continue
                sign = 1.0 if side == 0 else -1.0
                extra = [arms[0].path] if 0 in arms and not arms[0].empty else []
                arm = follow_through(nd, (sign * d[:m], sign * d[m]), extra)
                if arm.empty:
                    if arm.reached_branch is not None and arm.reached_branch < len(branches):
                        nd.cover(j, side, arm.reached_branch)  # a known branch leaves along this ray
                    elif not closed_on(arm, len(branches)) and arm.end is not BranchEnd.LEFT_RANGE:
                        failed_rays += 1
                        notes.append(f"branch point {nd.id} at {parameter_name} = {nd.point.lam:.6g}: the ray "
                                     f"{'+-'[side]}d{j} could not be followed: {arm.message}")
                arms[side] = arm
                if side == 0 and arm.end is BranchEnd.CLOSED:
                    break  # it came back along the other ray
            kept = {side: a for side, a in arms.items() if not a.empty}
            if kept:
                bid = store(kept.get(1), kept.get(0), nd, j, depth)
                if 1 in arms and closed_on(arms[1], bid) and 0 in kept:
                    nd.cover(j, 1, bid)
    frozen_nodes = tuple(nd.frozen() for nd in nodes)
    if unexplored:
        status = DiagramStatus.BUDGET_EXHAUSTED
        message = (f"{len(branches)} branches, {len(nodes)} branch points; {unexplored} rays left unexplored by the "
                   f"budget (max_branches = {branching.max_branches}, max_depth = {branching.max_depth})")
    else:
        status = DiagramStatus.COMPLETE
        message = f"{len(branches)} branches, {len(nodes)} branch points"
    if failed_rays:
        message += f"; {failed_rays} rays failed at their first step (see notes)"
    return BifurcationDiagram(tuple(branches), frozen_nodes, (lam_min, lam_max), status, message, tuple(notes),
                              counter[0])
