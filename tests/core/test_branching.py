"""Branch points, branch switching and bifurcation diagrams on toy problems with known answers.

No rods: pitchforks (super- and subcritical), transcritical points (straight and on a curved,
rotated branch), secondary pitchforks of a two-unknown system, folds and branch points on one
path (apart and inside one bracket), a closed branch through two branch points (reached from
both), and a sparse discretized elastica with its symmetry-breaking pitchfork.

Every diagram goes through :func:`check_diagram`: every stored point solves ``R = 0``, folds
sit inside their brackets with ``t_lam = 0``, branch points lie on every branch they list,
the ends lie on the range bounds, and no two branches cover the same curve.

Tolerances: points are converged by the engine to ``max |R| <= 1e-10`` (its default), so
residual checks use 1e-9. Checks of an analytic curve through the points use 1e-7: the toys'
residuals factor as ``R = x * (curve)``, so the curve's equation holds to ``|R| / |x|``, and new
branches start ``switch_step = 1e-3`` from their branch point (measured: up to 4e-9). Branch
points are asked to 1e-6 in ``lam`` (the issue's requirement); the measured errors are far
smaller and are quoted where they are asserted.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.optimize
import scipy.sparse
import scipy.special

from ringfold.branching import (BifurcationDiagram, BranchEnd, BranchingSettings, DiagramStatus, PointKind,
                                bifurcation_diagram, bordered_det_sign, follow_branch, locate_special_points)
from ringfold.continuation import ContinuationSettings, Evaluation, SpecialPointKind, Status, continue_branch

#: What the engine converges points to (ContinuationSettings.tolerance) with a margin of 10.
RESIDUAL = 1e-9
#: The issue's requirement on branch-point locations.
LOCATION = 1e-6
#: Analytic curves through converged points: |R| / |x| with |x| >= switch_step (see above).
CURVE = 1e-7


# --- toy problems ---------------------------------------------------------------------------

class Pitchfork:
    """``R = x (lam - sign x^2)``: trivial branch, branch point at 0, new branch ``lam = sign x^2``."""

    def __init__(self, sign: float):
        self.sign = sign

    def evaluate(self, X, lam):
        x = X[0]
        return Evaluation(np.array([x * (lam - self.sign * x * x)]), np.array([[lam - 3 * self.sign * x * x]]),
                          np.array([x]))


class Transcritical:
    """``R = x (lam - x)``: the branches ``x = 0`` and ``x = lam`` exchange stability at 0."""

    def evaluate(self, X, lam):
        x = X[0]
        return Evaluation(np.array([x * (lam - x)]), np.array([[lam - 2 * x]]), np.array([x]))


class CurvedTranscritical:
    """A transcritical point on curved branches in rotated coordinates (no invariant subspace).

    ``R(y, lam) = Q F(Q^T y - c(lam), lam)`` with ``F(u) = (u1 (lam - u1), u2 - u1^2)``,
    ``c = (0.5 sin lam, 0.3 lam)`` and ``Q`` a rotation: the branches are
    ``y = Q (c + (0, 0))`` and ``y = Q (c + (lam, lam^2))``, crossing at ``y = 0, lam = 0`` with
    tangents along ``(Q (0.5, 0.3), 1)`` and ``(Q (1.5, 0.3), 1)``.
    """

    Q = np.array([[math.cos(0.6), -math.sin(0.6)], [math.sin(0.6), math.cos(0.6)]])

    def u(self, y, lam):
        return self.Q.T @ y - np.array([0.5 * math.sin(lam), 0.3 * lam])

    def evaluate(self, y, lam):
        Q = self.Q
        dc = np.array([0.5 * math.cos(lam), 0.3])
        u = self.u(y, lam)
        F = np.array([u[0] * (lam - u[0]), u[1] - u[0] ** 2])
        F_u = np.array([[lam - 2 * u[0], 0.0], [-2 * u[0], 1.0]])
        F_lam = np.array([u[0], 0.0])
        return Evaluation(Q @ F, Q @ F_u @ Q.T, Q @ (F_lam - F_u @ dc))


class SecondaryPitchforks:
    """``R = (x1 (lam - x1^2 - x2^2/2), x2 (lam - 1 - x1^2/2 - x2^2))``.

    Trivial branch with branch points at ``lam = 0`` (mode x1) and ``lam = 1`` (mode x2);
    the x1-branch ``x1^2 = lam`` has secondary pitchforks at ``(+-sqrt 2, 0, 2)`` where the
    mixed branches ``x1^2 = 2 (lam + 1) / 3``, ``x2^2 = 2 (lam - 2) / 3`` leave; the x2-branch
    ``x2^2 = lam - 1`` has none (``lam - x2^2 / 2 = (lam + 1) / 2 > 0``).
    """

    def evaluate(self, X, lam):
        a, b = X
        r = np.array([a * (lam - a * a - 0.5 * b * b), b * (lam - 1 - 0.5 * a * a - b * b)])
        J = np.array([[lam - 3 * a * a - 0.5 * b * b, -a * b], [-a * b, lam - 1 - 0.5 * a * a - 3 * b * b]])
        return Evaluation(r, J, np.array([a, b]))


class FoldsAndPitchfork:
    """``R = (x1^3 - 3 x1 - lam, x2 (x1 - c - x2^2))``.

    The path ``x2 = 0`` is an S-curve with folds at ``x1 = -+1`` (``lam = +-2``) and a
    pitchfork at ``x1 = c`` (``lam = c^3 - 3c``); the new branch ``x1 = c + x2^2`` has folds
    where ``x1 = 1`` (``x2 = +-sqrt(1 - c)``, ``lam = -2``) when ``c < 1``.
    """

    def __init__(self, c: float):
        self.c = c

    def evaluate(self, X, lam):
        a, b = X
        r = np.array([a ** 3 - 3 * a - lam, b * (a - self.c - b * b)])
        J = np.array([[3 * a * a - 3, 0.0], [b, a - self.c - 3 * b * b]])
        return Evaluation(r, J, np.array([-1.0, 0.0]), np.array([a]), np.array([[1.0, 0.0]]), np.zeros(1))


class CircleThroughTwoBranchPoints:
    """``R = x (x^2 + lam^2 - 1)``: the circle meets the trivial branch at ``lam = -1`` and ``lam = 1``."""

    def evaluate(self, X, lam):
        x = X[0]
        return Evaluation(np.array([x * (x * x + lam * lam - 1)]), np.array([[3 * x * x + lam * lam - 1]]),
                          np.array([2 * x * lam]))


class Elastica:
    """A discretized elastica ``theta'' + lam sin(theta) = 0``, ``theta' = 0`` at both ends.

    ``N + 1`` nodes on ``[0, 1]``, the gradient of ``sum (theta_{i+1} - theta_i)^2 / (2 h^2) +
    lam sum w_i cos(theta_i)`` (trapezoid weights ``w``), so the Jacobian is symmetric and
    tridiagonal: a scipy CSC matrix, or dense on request. The straight state ``theta = 0`` loses
    stability at the discrete Euler load ``mu_1 = (4 / h^2) sin^2(pi h / 2)`` along the mode
    ``cos(pi s)``; the buckled branch's end angle ``alpha`` solves ``sqrt(lam) = 2 K(sin(alpha/2))``
    in the continuum (the pendulum's half period).
    """

    def __init__(self, N: int, sparse: bool = True):
        self.N, self.h, self.sparse = N, 1.0 / N, sparse
        self.w = np.ones(N + 1)
        self.w[[0, -1]] = 0.5

    @property
    def euler_load(self) -> float:
        return 4.0 / self.h ** 2 * math.sin(0.5 * math.pi * self.h) ** 2

    def evaluate(self, theta, lam):
        h2 = self.h ** 2
        d = np.diff(theta) / h2
        r = np.zeros(self.N + 1)
        r[:-1] += d
        r[1:] -= d
        r += self.w * lam * np.sin(theta)
        main = -2.0 / h2 * self.w + self.w * lam * np.cos(theta)
        off = np.full(self.N, 1.0 / h2)
        J = scipy.sparse.diags([off, main, off], [-1, 0, 1], format="csc")
        return Evaluation(r, J if self.sparse else J.toarray(), self.w * np.sin(theta))


# --- what every diagram must satisfy ----------------------------------------------------------

def _polyline_distance(q: np.ndarray, Z: np.ndarray) -> float:
    """Distance from q to the polyline through the rows of Z."""
    if len(Z) == 1:
        return float(np.linalg.norm(Z[0] - q))
    a, b = Z[:-1], Z[1:]
    ab = b - a
    u = np.clip(np.einsum("ij,ij->i", q - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300), 0.0, 1.0)
    return float(np.min(np.linalg.norm(a + u[:, None] * ab - q, axis=1)))


def check_diagram(problem, diagram: BifurcationDiagram) -> None:
    """Invariants of every diagram (see the module docstring)."""
    lo, hi = diagram.lam_range
    nodes = diagram.branch_points
    for b in diagram.branches:
        path = b.path
        for x, lam in zip(path.x, path.lam):
            assert np.max(np.abs(problem.evaluate(x, lam).residual)) <= RESIDUAL
        assert np.all(np.diff(path.s) > 0.0)
        for p in b.special_points:
            if p.kind is PointKind.FOLD:
                assert abs(p.tangent[-1]) <= 1e-6
                assert path.s[p.index] <= p.s <= path.s[p.index + 1]
            elif p.kind is PointKind.BRANCH_POINT:
                node = nodes[p.node]
                assert np.linalg.norm(node.z - p.z) <= 1e-6
                assert b.id in node.branches
                last = min(p.index + 1, len(path) - 1)
                assert path.s[p.index] <= p.s <= path.s[last]
            elif p.kind is PointKind.END and p.end is BranchEnd.LEFT_RANGE:
                assert p.lam in (lo, hi)
            assert p.kind is not PointKind.UNRESOLVED, p.note
    for node in nodes:
        assert np.max(np.abs(problem.evaluate(node.x, node.lam).residual)) <= RESIDUAL
        assert node.simple
        for branch in node.branches:  # every branch listed passes through the point
            assert node.id in [p.node for p in diagram.branches[branch].branch_points]
    # no two branches cover the same curve: away from the branch points (where distinct branches
    # meet) no point of one lies on the other; a duplicate would lie within the chord error
    # (kappa h^2 / 8, about 3e-4 for the one- and two-unknown toys' steps) of the other's polyline
    for a in diagram.branches:
        Za = np.column_stack([a.path.x, a.path.lam])
        for b in diagram.branches:
            if b.id <= a.id:
                continue
            for q in np.column_stack([b.path.x, b.path.lam]):
                if all(np.linalg.norm(q - node.z) > 0.05 for node in nodes):
                    assert _polyline_distance(q, Za) > 1e-3, f"branches {a.id} and {b.id} overlap near {q}"


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def _same_line(u, v) -> float:
    """Distance between the unit lines through u and v (0 when parallel, either sign)."""
    u, v = _unit(u), _unit(v)
    return float(min(np.linalg.norm(u - v), np.linalg.norm(u + v)))


# --- one unknown: pitchforks and transcritical points ----------------------------------------

@pytest.mark.parametrize("sign", [1.0, -1.0], ids=["supercritical", "subcritical"])
def test_pitchfork(sign):
    problem = Pitchfork(sign)
    diagram = bifurcation_diagram(problem, np.array([0.0]), -1.0, (-1.0, 1.0))
    check_diagram(problem, diagram)
    assert diagram.status is DiagramStatus.COMPLETE
    # two branches: the trivial one is not re-found from its own branch point
    assert len(diagram.branches) == 2 and len(diagram.branch_points) == 1
    (node,) = diagram.branch_points
    # measured: |lam| ~ 1e-17 (the trivial branch is exact, the test function linear in lam)
    assert abs(node.lam) <= LOCATION and abs(node.x[0]) <= LOCATION
    # directions: the trivial branch (0, 1) and the new one (1, 0); the central differences are
    # exact for a cubic, so only round-off remains (measured < 1e-15)
    tangents = node.directions.tangents
    assert sorted(_same_line(t, e) < 1e-8 for t in tangents for e in ([0, 1], [1, 0])) == [False, False, True, True]
    assert _same_line(node.directions.new, [1.0, 0.0]) < 1e-8
    assert diagram.connections() == ((0, (0, 1)),)
    assert all(r is not None for pair in node.rays for r in pair)
    trivial, new = diagram.branches
    assert np.all(trivial.path.x == 0.0)
    # the new branch, followed both ways from the branch point to the range's end lam = sign
    assert new.origin == 0 and new.depth == 1
    assert new.ends == (BranchEnd.LEFT_RANGE, BranchEnd.LEFT_RANGE)
    assert new.path.lam[0] == new.path.lam[-1] == sign
    assert sorted([new.path.x[0, 0], new.path.x[-1, 0]]) == pytest.approx([-1.0, 1.0], abs=1e-9)
    assert np.allclose(new.path.lam, sign * new.path.x[:, 0] ** 2, atol=CURVE)
    # the new branch's lam-extremum is the branch point itself, not a fold
    assert not new.folds and not trivial.folds
    assert [p.node for p in new.branch_points] == [0]
    # exchange of stability: a supercritical branch carries the det sign of the trivial branch
    # before the branch point (R_x = lam < 0), a subcritical one the sign after it
    signs = set(new.path.det_sign[new.path.det_sign != 0])
    assert signs == ({-1} if sign > 0 else {1})
    assert set(trivial.path.det_sign[trivial.path.lam < 0]) == {-1}


def test_transcritical():
    problem = Transcritical()
    diagram = bifurcation_diagram(problem, np.array([0.0]), -1.0, (-1.0, 1.0))
    check_diagram(problem, diagram)
    assert len(diagram.branches) == 2 and len(diagram.branch_points) == 1
    (node,) = diagram.branch_points
    assert abs(node.lam) <= LOCATION  # measured ~1e-17
    assert _same_line(node.directions.new, [1.0, 1.0]) < 1e-8
    new = diagram.branches[1]
    assert new.ends == (BranchEnd.LEFT_RANGE, BranchEnd.LEFT_RANGE)
    ends = sorted([(new.path.lam[0], new.path.x[0, 0]), (new.path.lam[-1], new.path.x[-1, 0])])
    assert np.allclose(ends, [(-1.0, -1.0), (1.0, 1.0)], atol=1e-9)
    assert np.allclose(new.path.x[:, 0], new.path.lam, atol=CURVE)
    assert not new.folds


def test_transcritical_on_curved_rotated_branches():
    """No invariant subspace: the corrector meets the branch point on a curved branch."""
    problem = CurvedTranscritical()
    diagram = bifurcation_diagram(problem, problem.Q @ np.array([0.5 * math.sin(-1.0), -0.3]), -1.0, (-1.0, 1.0))
    check_diagram(problem, diagram)
    assert len(diagram.branches) == 2 and len(diagram.branch_points) == 1
    (node,) = diagram.branch_points
    # measured: |lam| ~ 5e-15, |y| ~ 5e-15
    assert abs(node.lam) <= LOCATION and np.linalg.norm(node.x) <= LOCATION
    Q = problem.Q
    known = np.append(Q @ [0.5, 0.3], 1.0)
    new = np.append(Q @ [1.5, 0.3], 1.0)
    d = node.directions
    # central differences with step 1e-5: O(1e-10) error in the bifurcation equation (measured 1e-11)
    assert _same_line(d.tangents[d.along_path], known) < 1e-7
    assert _same_line(d.new, new) < 1e-7
    for branch, u1 in ((diagram.branches[0], lambda lam: 0.0 * lam), (diagram.branches[1], lambda lam: lam)):
        u = np.array([problem.u(y, lam) for y, lam in zip(branch.path.x, branch.path.lam)])
        assert np.allclose(u[:, 0], u1(branch.path.lam), atol=CURVE)
        assert np.allclose(u[:, 1], u[:, 0] ** 2, atol=CURVE)


# --- two unknowns: secondary pitchforks ---------------------------------------------------------

def test_secondary_pitchforks_off_the_trivial_branch():
    problem = SecondaryPitchforks()
    diagram = bifurcation_diagram(problem, np.zeros(2), -1.0, (-1.0, 3.0))
    check_diagram(problem, diagram)
    assert diagram.status is DiagramStatus.COMPLETE
    assert len(diagram.branches) == 5 and len(diagram.branch_points) == 4
    expected = {(0.0, 0.0, 0.0): 0, (0.0, 0.0, 1.0): 0, (math.sqrt(2), 0.0, 2.0): 1, (-math.sqrt(2), 0.0, 2.0): 1}
    found = {}
    for node in diagram.branch_points:
        (key,) = [k for k in expected if np.linalg.norm(node.z - np.array(k)) <= LOCATION]  # measured <= 4e-13
        found[key] = node
    assert set(found) == set(expected)

    def branch_ids(key):
        return found[key].branches

    trivial = diagram.branches[0]
    assert np.all(trivial.path.x == 0.0) and trivial.ends == (BranchEnd.ORIGIN, BranchEnd.LEFT_RANGE)
    (x1_branch,) = [b for b in diagram.branches if b.origin == found[(0.0, 0.0, 0.0)].id]
    (x2_branch,) = [b for b in diagram.branches if b.origin == found[(0.0, 0.0, 1.0)].id]
    mixed = [b for b in diagram.branches if b.depth == 2]
    assert len(mixed) == 2
    # connectivity
    assert branch_ids((0.0, 0.0, 0.0)) == (0, x1_branch.id)
    assert branch_ids((0.0, 0.0, 1.0)) == (0, x2_branch.id)
    for sign in (1.0, -1.0):
        key = (sign * math.sqrt(2), 0.0, 2.0)
        (m,) = [b for b in mixed if b.origin == found[key].id]
        assert branch_ids(key) == tuple(sorted((x1_branch.id, m.id)))
        # the mixed branch: x1 = sign sqrt(2 (lam + 1) / 3), x2^2 = 2 (lam - 2) / 3, both halves to lam = 3
        assert np.allclose(m.path.x[:, 0], sign * np.sqrt(2 * (m.path.lam + 1) / 3), atol=CURVE)
        assert np.allclose(m.path.x[:, 1] ** 2, 2 * (m.path.lam - 2) / 3, atol=CURVE)
        assert m.ends == (BranchEnd.LEFT_RANGE, BranchEnd.LEFT_RANGE)
        assert sorted([m.path.x[0, 1], m.path.x[-1, 1]]) == pytest.approx([-math.sqrt(2 / 3), math.sqrt(2 / 3)],
                                                                           abs=1e-9)
        # directions at the secondary point: the x1-branch (dx1/dlam = 1 / (2 sqrt 2)) and the mode x2
        d = found[key].directions
        assert _same_line(d.tangents[d.along_path], [sign / (2 * math.sqrt(2)), 0.0, 1.0]) < 1e-7
        assert _same_line(d.new, [0.0, 1.0, 0.0]) < 1e-7
    assert np.allclose(x1_branch.path.x[:, 0] ** 2, x1_branch.path.lam, atol=CURVE)
    assert np.allclose(x2_branch.path.x[:, 1] ** 2, x2_branch.path.lam - 1, atol=CURVE)
    assert len(x1_branch.branch_points) == 3 and len(x2_branch.branch_points) == 1


def test_budgets_leave_rays_unexplored_and_say_so():
    problem = SecondaryPitchforks()
    shallow = bifurcation_diagram(problem, np.zeros(2), -1.0, (-1.0, 3.0), branching=BranchingSettings(max_depth=1))
    check_diagram(problem, shallow)
    assert shallow.status is DiagramStatus.BUDGET_EXHAUSTED
    assert len(shallow.branches) == 3 and len(shallow.branch_points) == 4
    assert "4 rays left unexplored" in shallow.message  # the mode-x2 rays of the two secondary points
    few = bifurcation_diagram(problem, np.zeros(2), -1.0, (-1.0, 3.0), branching=BranchingSettings(max_branches=2))
    assert few.status is DiagramStatus.BUDGET_EXHAUSTED and len(few.branches) == 2


# --- folds and branch points on one path -----------------------------------------------------------

def _s_curve_start():
    return np.array([float(min(r.real for r in np.roots([1, 0, -3, 4.0]) if abs(r.imag) < 1e-12)), 0.0])


def test_folds_and_a_branch_point_on_one_path_are_told_apart():
    problem = FoldsAndPitchfork(0.0)
    diagram = bifurcation_diagram(problem, _s_curve_start(), -4.0, (-4.0, 4.0))
    check_diagram(problem, diagram)
    assert len(diagram.branches) == 2 and len(diagram.branch_points) == 1
    start, new = diagram.branches
    inner = [p for p in start.special_points if p.kind is not PointKind.END]
    assert [p.kind for p in inner] == [PointKind.FOLD, PointKind.BRANCH_POINT, PointKind.FOLD]
    # folds located as roots of t_lam to 1e-10 in sigma: lam to ~1e-13 (measured <= 5e-13)
    assert [p.lam for p in inner] == pytest.approx([2.0, 0.0, -2.0], abs=1e-9)
    assert [p.x[0] for p in inner] == pytest.approx([-1.0, 0.0, 1.0], abs=1e-6)
    # the new branch x1 = x2^2: its own folds at (1, -+1, -2) and the branch point in between
    inner = [p for p in new.special_points if p.kind is not PointKind.END]
    assert [p.kind for p in inner] == [PointKind.FOLD, PointKind.BRANCH_POINT, PointKind.FOLD]
    assert [p.lam for p in inner] == pytest.approx([-2.0, 0.0, -2.0], abs=1e-9)
    assert sorted(abs(p.x[1]) for p in new.folds) == pytest.approx([1.0, 1.0], abs=1e-6)
    assert np.allclose(new.path.x[:, 0], new.path.x[:, 1] ** 2, atol=CURVE)
    # the engine's own tally: turning points and branch points in the path's special points
    kinds = [sp.kind for sp in start.path.special_points]
    assert kinds == [SpecialPointKind.TURNING_POINT, SpecialPointKind.BRANCH_POINT, SpecialPointKind.TURNING_POINT]


@pytest.mark.parametrize("c", [0.999, 1.01])
def test_a_fold_and_a_branch_point_in_one_bracket(c):
    """The pitchfork sits 1e-3 (or 1e-2) in x1 from the fold at x1 = 1: inside one step, where
    det(R_x) changes sign twice and the engine's crude check sees only the turning point."""
    problem = FoldsAndPitchfork(c)
    crude = continue_branch(problem, _s_curve_start(), -4.0, 4.0)
    assert [sp.kind for sp in crude.special_points] == [SpecialPointKind.TURNING_POINT] * 2
    points = locate_special_points(problem, crude)
    assert [p.kind for p in points].count(PointKind.BRANCH_POINT) == 1
    (bp,) = [p for p in points if p.kind is PointKind.BRANCH_POINT]
    (fold,) = [p for p in points if p.kind is PointKind.FOLD and p.lam < 0]
    assert bp.index == fold.index  # one bracket
    assert bp.lam == pytest.approx(c ** 3 - 3 * c, abs=LOCATION)  # measured ~1e-15
    assert bp.x[0] == pytest.approx(c, abs=LOCATION)
    assert fold.lam == pytest.approx(-2.0, abs=1e-9) and fold.x[0] == pytest.approx(1.0, abs=1e-6)
    # ordered along the path: x1 grows through this part of the S
    assert (bp.s < fold.s) == (c < 1.0)
    diagram = bifurcation_diagram(problem, _s_curve_start(), -4.0, (-4.0, 4.0))
    check_diagram(problem, diagram)
    new = diagram.branches[1]
    if c < 1.0:  # the new branch folds at x2 = +-sqrt(1 - c) = +-0.032, within a few switch steps
        assert sorted(abs(p.x[1]) for p in new.folds) == pytest.approx([math.sqrt(1 - c)] * 2, abs=1e-6)
    else:
        assert not new.folds


# --- a closed branch reached from two branch points ----------------------------------------------

@pytest.mark.parametrize("x0, lam0", [(0.0, -2.0), (0.0, 2.0), (1.0, 0.0)],
                         ids=["trivial-upward", "trivial-downward", "on-the-circle"])
def test_a_branch_reached_twice_is_stored_once(x0, lam0):
    problem = CircleThroughTwoBranchPoints()
    diagram = bifurcation_diagram(problem, np.array([x0]), lam0, (-2.0, 2.0))
    check_diagram(problem, diagram)
    assert diagram.status is DiagramStatus.COMPLETE
    assert len(diagram.branches) == 2 and len(diagram.branch_points) == 2
    (circle,) = [b for b in diagram.branches if np.max(np.abs(b.path.x)) > 0.5]
    (line,) = [b for b in diagram.branches if b is not circle]
    assert np.allclose(circle.path.x[:, 0] ** 2 + circle.path.lam ** 2, 1.0, atol=CURVE)
    assert BranchEnd.CLOSED in circle.ends
    # traversed exactly once: its length is the circumference (twice it for a duplicate); the
    # recorded s sums chords, short by alpha^2 / 24 of each step turning by alpha <= 0.3 rad
    # (at most 0.025 for the circle; measured 2e-3)
    assert circle.path.s[-1] == pytest.approx(2 * math.pi, abs=0.025)
    assert np.allclose(line.path.x, 0.0, atol=CURVE)
    assert line.path.lam[0] == -line.path.lam[-1] and {line.path.lam[0], line.path.lam[-1]} == {-2.0, 2.0}
    # both branch points join both branches, each ray covered
    assert sorted(abs(node.lam) for node in diagram.branch_points) == pytest.approx([1.0, 1.0], abs=1e-7)
    assert {branches for _, branches in diagram.connections()} == {(0, 1)}
    for node in diagram.branch_points:
        assert all(r is not None for pair in node.rays for r in pair)
        # the circle's tangent is vertical there: its lam-extrema are the branch points, not folds
        assert _same_line(node.directions.tangents[0], [1.0, 0.0]) < 1e-7 or \
            _same_line(node.directions.tangents[1], [1.0, 0.0]) < 1e-7
    assert not circle.folds and not line.folds


# --- a sparse problem ------------------------------------------------------------------------------

def _forbid_densifying(monkeypatch):
    def refuse(self, *args, **kwargs):
        raise AssertionError("a sparse Jacobian was made dense")
    for cls in (scipy.sparse.csc_matrix, scipy.sparse.csr_matrix, scipy.sparse.coo_matrix):
        monkeypatch.setattr(cls, "toarray", refuse)
        monkeypatch.setattr(cls, "todense", refuse)


def test_sparse_elastica_pitchfork(monkeypatch):
    settings = ContinuationSettings(max_lam_step=0.25)
    dense = Elastica(40, sparse=False)
    dense_diagram = bifurcation_diagram(dense, np.zeros(41), 5.0, (5.0, 15.0), settings)
    _forbid_densifying(monkeypatch)
    problem = Elastica(40)
    with pytest.raises(AssertionError, match="made dense"):  # the guard is in place
        problem.evaluate(np.zeros(41), 5.0).jac_x.toarray()
    diagram = bifurcation_diagram(problem, np.zeros(41), 5.0, (5.0, 15.0), settings)
    check_diagram(problem, diagram)
    assert len(diagram.branches) == 2 and len(diagram.branch_points) == 1
    (node,) = diagram.branch_points
    # the discrete Euler load, measured to 2e-13 (relative 2e-14)
    assert node.lam == pytest.approx(problem.euler_load, abs=LOCATION)
    mode = np.append(np.cos(math.pi * np.arange(41) / 40), 0.0)
    assert _same_line(node.directions.new, mode) < 1e-8  # measured 2e-14
    # the same point from the dense Jacobians (different LU: round-off only)
    assert dense_diagram.branch_points[0].lam == pytest.approx(node.lam, abs=1e-9)
    buckled = diagram.branches[1]
    assert buckled.ends == (BranchEnd.LEFT_RANGE, BranchEnd.LEFT_RANGE)
    # the two halves are mirror images theta -> -theta
    assert np.allclose(buckled.path.x[0], -buckled.path.x[-1], atol=1e-9)


def test_sparse_elastica_buckled_branch_converges_at_second_order():
    """The end angle at lam = 15 against the elastica's, on two meshes: the discretization's
    O(h^2) error, observed as a rate (the branch is the right one, not just a solution)."""
    k = scipy.optimize.brentq(lambda k: 2.0 * scipy.special.ellipk(k * k) - math.sqrt(15.0), 1e-6, 0.999)
    alpha = 2.0 * math.asin(k)
    settings = ContinuationSettings(max_lam_step=0.5)
    errors = []
    for N in (20, 40):
        diagram = bifurcation_diagram(Elastica(N), np.zeros(N + 1), 8.0, (8.0, 15.0), settings)
        buckled = diagram.branches[1].path
        errors.append(abs(abs(buckled.x[-1, 0]) - alpha))
    rate = math.log2(errors[0] / errors[1])
    assert errors[1] < 2e-3  # measured 9.0e-4 rad at N = 40 (3.6e-3 at N = 20)
    assert rate == pytest.approx(2.0, abs=0.1)  # measured 2.00


# --- the pieces on their own -----------------------------------------------------------------------

def test_branch_point_of_an_engine_path_is_located_accurately():
    problem = Pitchfork(1.0)
    path = continue_branch(problem, np.array([0.0]), -1.0, 1.0)
    (crude,) = path.special_points
    assert abs(crude.lam) > 1e-3  # the engine's midpoint of the bracket
    (bp,) = locate_special_points(problem, path)
    assert bp.kind is PointKind.BRANCH_POINT and abs(bp.lam) <= LOCATION  # measured ~1e-17
    assert path.lam[bp.index] < bp.lam < path.lam[bp.index + 1]
    assert _same_line(bp.directions.new, [1.0, 0.0]) < 1e-8


def test_bordered_determinant_keeps_its_sign_at_folds():
    problem = FoldsAndPitchfork(5.0)  # no branch point in range: the S-curve alone
    path = continue_branch(problem, _s_curve_start(), -4.0, 4.0)
    tau = bordered_det_sign(path)
    # det(R_x) flips at both folds, det of the bordered Jacobian does not
    assert np.count_nonzero(np.diff(path.det_sign)) == 2
    assert len(set(tau)) == 1
    points = locate_special_points(problem, path)
    assert [p.kind for p in points] == [PointKind.FOLD, PointKind.FOLD]
    # continue_branch's Hermite estimates are good to ~3e-6; the located folds to ~1e-13
    assert [p.lam for p in points] == pytest.approx([2.0, -2.0], abs=1e-9)
    trivial = continue_branch(Pitchfork(1.0), np.array([0.0]), -1.0, 1.0)
    assert np.count_nonzero(np.diff(bordered_det_sign(trivial))) == 1


class Circle:
    """``R = x^2 + lam^2 - 1``: one closed branch, folds at ``lam = +-1``."""

    def evaluate(self, X, lam):
        x = X[0]
        return Evaluation(np.array([x * x + lam * lam - 1]), np.array([[2 * x]]), np.array([2 * lam]))


def test_follow_branch_closes_on_itself():
    out = follow_branch(Circle(), np.array([1.0]), 0.0, (np.array([0.0]), 1.0), (-2.0, 2.0))
    assert out.end is BranchEnd.CLOSED and out.path.status is Status.COMPLETED
    assert out.path.x[-1, 0] == pytest.approx(1.0, abs=1e-12) and abs(out.path.lam[-1]) <= 1e-12
    assert out.path.s[-1] == pytest.approx(2 * math.pi, abs=0.025)  # chords: see the circle above
    folds = locate_special_points(Circle(), out.path)
    assert [p.kind for p in folds] == [PointKind.FOLD, PointKind.FOLD]
    assert [p.lam for p in folds] == pytest.approx([1.0, -1.0], abs=1e-9)


def test_follow_branch_step_budget_and_known_points():
    budget = follow_branch(Circle(), np.array([1.0]), 0.0, (np.array([0.0]), 1.0), (-2.0, 2.0),
                           ContinuationSettings(max_steps=5))
    assert budget.end is BranchEnd.STEP_BUDGET and len(budget.path) == 6
    assert budget.path.status is Status.MAX_STEPS
    problem = Pitchfork(1.0)
    trivial = continue_branch(problem, np.array([0.0]), -1.0, 1.0)
    # from the branch point along the trivial branch, which is known: recognised at the first step
    again = follow_branch(problem, np.array([0.0]), 0.0, np.array([0.0, 1.0]), (-1.0, 1.0), first_step=1e-3,
                          known_branches=[trivial], singular_start=True)
    assert again.end is BranchEnd.REACHED_KNOWN and again.reached_branch == 0 and again.empty
    # along the trivial branch to a known point: ends on it
    to_point = follow_branch(problem, np.array([0.0]), -1.0, np.array([0.0, 1.0]), (-1.0, 1.0),
                             known_points=[np.array([0.0, 0.0])])
    assert to_point.end is BranchEnd.REACHED_KNOWN and to_point.reached_point == 0
    assert to_point.path.lam[-1] == 0.0 and to_point.path.det_sign[-1] == 0


def test_start_failure_is_a_status():
    class Nowhere:
        def evaluate(self, X, lam):
            return Evaluation(np.array([X[0] ** 2 + 1.0]), np.array([[2 * X[0]]]), np.array([0.0]))

    diagram = bifurcation_diagram(Nowhere(), np.array([0.3]), 0.0, (-1.0, 1.0))
    assert diagram.status is DiagramStatus.START_FAILED and not diagram.branches
    assert "did not converge" in diagram.message


@pytest.mark.parametrize("lam_range, match", [((0.5, 1.0), r"start lam = 0 is outside the range \[0.5, 1\]"),
                                              ((1.0, -1.0), "min < max"), ((0.0,), "two numbers")])
def test_bad_ranges_are_refused(lam_range, match):
    with pytest.raises(ValueError, match=match):
        bifurcation_diagram(Pitchfork(1.0), np.array([0.0]), 0.0, lam_range)


@pytest.mark.parametrize("kwargs", [{"switch_step": 0.0}, {"location_tolerance": -1.0}, {"max_branches": 0},
                                    {"max_depth": -1}, {"same_point_tolerance": math.nan}, {"max_depth": 1.5}])
def test_bad_branching_settings(kwargs):
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        BranchingSettings(**kwargs)


def test_zero_tangent_is_refused():
    with pytest.raises(ValueError, match="non-zero"):
        follow_branch(Pitchfork(1.0), np.array([0.0]), 0.0, np.zeros(2), (-1.0, 1.0))
