"""The continuation engine on toy problems with known folds (no rods involved)."""

import dataclasses
import math

import numpy as np
import pytest

from ringfold.continuation import (ContinuationSettings, Evaluation, SpecialPointKind, Status, continue_branch,
                                   newton)


class Cubic:
    """R(x, lam) = x^3 - 3x - lam, coupled to a passive second unknown y = x / 2.

    Folds at x = -1 (lam = 2) and x = 1 (lam = -2): starting at lam = -4 the branch
    turns twice before reaching lam = 4. Observable: x, with gradient (1, 0).
    """

    def evaluate(self, X, lam):
        x, y = X
        r = np.array([x**3 - 3 * x - lam, y - 0.5 * x])
        J = np.array([[3 * x**2 - 3, 0.0], [-0.5, 1.0]])
        return Evaluation(r, J, np.array([-1.0, 0.0]), np.array([x]), np.array([[1.0, 0.0]]), np.zeros(1))


def _start_x(lam):
    roots = np.roots([1, 0, -3, -lam])
    return float(min(roots[abs(roots.imag) < 1e-12].real))


def test_cubic_s_curve_turning_points_and_stability():
    x0 = _start_x(-4.0)
    br = continue_branch(Cubic(), np.array([x0, x0 / 2]), -4.0, 4.0)
    assert br.status is Status.COMPLETED
    assert br.lam[-1] == 4.0
    tps = [sp for sp in br.special_points if sp.kind is SpecialPointKind.TURNING_POINT]
    # exact folds at lam = +2 then -2; cubic Hermite location error is O(h^4), h <= 0.05 in lam
    assert [round(sp.lam, 4) for sp in tps] == [2.0, -2.0]
    for sp, exact in zip(tps, (2.0, -2.0)):
        assert sp.lam == pytest.approx(exact, abs=1e-5)
    # det(R_x) changes sign at each fold: parity 0 -> 1 -> 0 along the S
    assert list(np.unique(br.stability_parity)) == [0, 1]
    middle = br.stability_parity == 1
    assert np.all(np.abs(br.x[middle, 0]) <= 1.0 + 1e-9)   # the unstable middle part |x| < 1
    assert np.all(br.residual_norm <= 1e-10)
    # observable derivative along the path equals dx/ds from the tangent
    assert np.allclose(br.observables_ds[:, 0], br.tangent_x[:, 0], atol=1e-14)
    # passive unknown stays consistent
    assert np.allclose(br.x[:, 1], br.x[:, 0] / 2, atol=1e-12)


def test_steps_resolve_the_parameter():
    x0 = _start_x(-4.0)
    settings = ContinuationSettings(max_lam_step=0.02)
    br = continue_branch(Cubic(), np.array([x0, x0 / 2]), -4.0, 4.0, settings)
    # the limit applies to the predictor; the corrector may move lam up to 20 % further
    assert np.max(np.abs(np.diff(br.lam))) <= 0.02 * 1.2
    assert np.median(np.abs(np.diff(br.lam))) == pytest.approx(0.02, rel=1e-3)


class Pitchfork:
    """R = x (lam - x^2): the trivial branch x = 0 loses stability at lam = 0 without a fold."""

    def evaluate(self, X, lam):
        x = X[0]
        return Evaluation(np.array([x * (lam - x * x)]), np.array([[lam - 3 * x * x]]), np.array([x]))


def test_branch_point_is_detected_inside_its_bracket():
    br = continue_branch(Pitchfork(), np.array([0.0]), -1.0, 1.0)
    assert br.status is Status.COMPLETED
    (bp,) = br.special_points
    assert bp.kind is SpecialPointKind.BRANCH_POINT
    assert br.lam[bp.index] < 0.0 < br.lam[bp.index + 1]
    assert np.all(br.stability_parity[br.lam > 0] == 1)


class Blowup:
    """R = x - lam, but undefined (NaN) past lam = 0.5: the engine must stop cleanly."""

    def evaluate(self, X, lam):
        if lam > 0.5:
            return Evaluation(np.array([math.nan]), np.array([[1.0]]), np.array([-1.0]))
        return Evaluation(np.array([X[0] - lam]), np.array([[1.0]]), np.array([-1.0]))


def test_failure_keeps_the_converged_part_with_a_reason():
    br = continue_branch(Blowup(), np.array([0.0]), 0.0, 1.0, parameter_name="theta")
    assert br.status is Status.STEP_TOO_SMALL
    assert "theta" in br.message and "not finite" in br.message
    assert br.lam.max() <= 0.5
    assert br.lam.max() > 0.5 - 1e-5  # it got as close as the minimum step allows
    assert np.allclose(br.x[:, 0], br.lam)


def test_start_failure_is_reported():
    br = continue_branch(Blowup(), np.array([0.0]), 0.7, 1.0)
    assert br.status is Status.START_FAILED
    assert len(br) == 0


class Parabola:
    """R = x^2 + lam - 1: from (x=1, lam=0) the branch folds at lam = 1 and returns."""

    def evaluate(self, X, lam):
        x = X[0]
        return Evaluation(np.array([x * x + lam - 1]), np.array([[2 * x]]), np.array([1.0]))


def test_branch_that_turns_back():
    br = continue_branch(Parabola(), np.array([1.0]), 0.0, 2.0)
    assert br.status is Status.TURNED_BACK
    (tp,) = br.special_points
    # cubic Hermite location error O(h^4) with arclength steps h ~ 0.05: ~6e-6
    assert tp.lam == pytest.approx(1.0, abs=1e-5)
    assert br.x[-1, 0] < 0  # came back down the other half


def test_newton_quadratic_convergence():
    out = newton(Cubic(), np.array([3.0, 0.0]), 0.0, tolerance=1e-13)
    assert out.converged
    assert out.x[0] == pytest.approx(math.sqrt(3.0), rel=1e-13)
    assert out.iterations <= 8


@pytest.mark.parametrize("kwargs", [{"initial_step": 0.0}, {"max_lam_step": -1.0}, {"max_iterations": 0},
                                    {"min_step": 1.0, "max_step": 0.5}])
def test_bad_settings(kwargs):
    with pytest.raises(ValueError):
        ContinuationSettings(**kwargs)


# --- chord corrector, quadratic predictor and the compiled dense LU -------------------------
from ringfold.continuation import _dense_tangent, _tangent_and_det_sign  # noqa: E402
from ringfold.dense import _bordered_lu, _lu_factor, _lu_solve  # noqa: E402


class CubicWithResidual(Cubic):
    """:class:`Cubic` that also offers the residual alone: the engine then uses the chord corrector."""

    def __init__(self):
        self.residual_calls = 0

    def residual(self, X, lam):
        self.residual_calls += 1
        return self.evaluate(X, lam).residual


def test_compiled_lu_solves_like_numpy_and_gives_the_determinant_sign():
    rng = np.random.default_rng(7)
    for n in (1, 2, 3, 5, 17, 53):
        for trial in range(20):
            A = rng.standard_normal((n, n))
            if trial % 4 == 1:  # a permutation matrix times a diagonal: pure pivoting, known parity
                perm = rng.permutation(n)
                A = np.eye(n)[perm] * rng.uniform(0.5, 2.0, n) * rng.choice([-1.0, 1.0], n)
            elif trial % 4 == 2:  # banded with a dense border, like the shooting systems
                A = np.triu(np.tril(A, 13), -13)
                A[-1] = rng.standard_normal(n)
            b = rng.standard_normal(n)
            LU = A.copy()
            piv, sign = _lu_factor(LU)
            x = _lu_solve(LU, piv, b)
            expected = np.linalg.solve(A, b)
            assert np.max(np.abs(x - expected)) <= 1e-12 * max(1.0, np.max(np.abs(expected))), (n, trial)
            assert sign == int(np.sign(np.linalg.slogdet(A)[0])), (n, trial)


def test_compiled_lu_reports_an_exactly_singular_matrix():
    A = np.array([[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 1.0, 5.0]])
    _, sign = _lu_factor(A.copy())
    assert sign == 0
    Z = np.zeros((4, 4))
    assert _lu_factor(Z)[1] == 0


def test_dense_tangent_matches_the_general_path():
    rng = np.random.default_rng(3)
    for trial in range(30):
        n = 6
        J = rng.standard_normal((n, n))
        ev = Evaluation(rng.standard_normal(n), J, rng.standard_normal(n))
        previous = None if trial % 3 == 0 else (rng.standard_normal(n), float(rng.standard_normal()))
        (tx, tl), sign, lu = _dense_tangent(ev, previous)
        (ux, ul), usign = _tangent_and_det_sign(ev, previous)
        assert sign == usign == int(np.sign(np.linalg.det(J)))
        assert np.allclose(tx, ux, atol=1e-12) and tl == pytest.approx(ul, abs=1e-12)
        # the factorisation is that of the bordered matrix
        bx, bl = previous if previous is not None else (np.zeros(n), 1.0)
        B = np.block([[J, ev.jac_lam[:, None]], [bx[None, :], np.array([[bl]])]])
        rhs = rng.standard_normal(n + 1)
        assert np.allclose(_lu_solve(lu.lu, lu.piv, rhs), np.linalg.solve(B, rhs), atol=1e-10)
        LU, piv, sb = _bordered_lu(J, ev.jac_lam, bx, bl)
        assert sb == int(np.sign(np.linalg.det(B)))


def test_chord_corrector_follows_the_same_s_curve():
    x0 = _start_x(-4.0)
    start = np.array([x0, x0 / 2])
    classic = continue_branch(Cubic(), start, -4.0, 4.0)
    problem = CubicWithResidual()
    chord = continue_branch(problem, start, -4.0, 4.0)
    assert chord.status is Status.COMPLETED and chord.lam[-1] == 4.0
    assert problem.residual_calls == chord.residual_evaluations > 0
    # one evaluation with Jacobians per accepted point (plus the start and end solves), the rest residuals
    assert chord.evaluations < classic.evaluations
    assert chord.evaluations <= len(chord) + 8
    tps = [sp.lam for sp in chord.special_points if sp.kind is SpecialPointKind.TURNING_POINT]
    assert tps == pytest.approx([2.0, -2.0], abs=1e-5)
    assert [sp.kind for sp in chord.special_points] == [sp.kind for sp in classic.special_points]
    assert list(np.unique(chord.stability_parity)) == [0, 1]
    assert np.all(chord.residual_norm <= 1e-10)
    # every point is on the curve and the recorded tangents are its tangents
    x = chord.x[:, 0]
    assert np.allclose(x**3 - 3 * x - chord.lam, 0.0, atol=1e-10)
    assert np.allclose(chord.tangent_x[:, 0] * (3 * x**2 - 3), chord.tangent_lam, atol=1e-9)
    # the same parity pattern along the path: det(R_x) = 3 x^2 - 3
    assert np.array_equal(chord.det_sign, np.sign(3 * x**2 - 3).astype(int))


def test_the_original_algorithm_is_still_available():
    x0 = _start_x(-4.0)
    start = np.array([x0, x0 / 2])
    classic = continue_branch(Cubic(), start, -4.0, 4.0)
    problem = CubicWithResidual()
    forced = continue_branch(problem, start, -4.0, 4.0, ContinuationSettings(corrector="newton", predictor="tangent"))
    assert problem.residual_calls == 0 and forced.residual_evaluations == 0
    assert np.array_equal(forced.lam, classic.lam) and np.array_equal(forced.x, classic.x)
    assert forced.evaluations == classic.evaluations


def test_quadratic_predictor_path_agrees_with_the_tangent_predictor():
    x0 = _start_x(-4.0)
    start = np.array([x0, x0 / 2])
    a = continue_branch(Cubic(), start, -4.0, 4.0, ContinuationSettings(predictor="tangent"))
    b = continue_branch(Cubic(), start, -4.0, 4.0, ContinuationSettings(predictor="quadratic"))
    assert a.status is b.status is Status.COMPLETED
    # both sample the same curve x^3 - 3x = lam, at similar resolution, with the same folds
    assert abs(len(a) - len(b)) <= 0.1 * len(a)
    assert [round(sp.lam, 5) for sp in a.special_points] == [round(sp.lam, 5) for sp in b.special_points]
    assert np.sum(b.iterations) <= np.sum(a.iterations)


@pytest.mark.parametrize("kwargs", [{"corrector": "broyden"}, {"predictor": "cubic"}, {"max_chord_iterations": 0}])
def test_bad_algorithm_settings(kwargs):
    with pytest.raises(ValueError):
        ContinuationSettings(**kwargs)


# --- regrowth of steps cut short ---------------------------------------------------------------
class Pothole:
    """R = x - lam (the branch x = lam), refusing (NaN) every step longer than ``short``
    in lam that ends inside ``(a, b)``: the steps are cut there and regrow past ``b``. The
    tangent predictor lands exactly on the line, so every corrector takes one evaluation."""

    def __init__(self, a=0.5, b=0.6, short=1e-3):
        self.a, self.b, self.short = a, b, short
        self.accepted = 0.0

    def evaluate(self, X, lam):
        if self.a < lam < self.b and lam - self.accepted > self.short:
            return Evaluation(np.array([math.nan]), np.array([[1.0]]), np.array([-1.0]))
        if abs(X[0] - lam) < 1e-14:
            self.accepted = lam
        return Evaluation(np.array([X[0] - lam]), np.array([[1.0]]), np.array([-1.0]))


@pytest.mark.parametrize("regrowth", [0.5, 1.0])
def test_steps_cut_short_regrow_with_the_regrowth_exponent(regrowth):
    """Past the pothole every step grows by ``(target / 1) ** exponent``: the regrowth
    exponent while the step is below ``REGROWTH_BELOW`` times the largest step taken, 0.5
    above it (and everywhere by default)."""
    from ringfold.continuation import REGROWTH_BELOW

    settings = ContinuationSettings(target_iterations=2, step_regrowth=regrowth, max_lam_step=0.04)
    br = continue_branch(Pothole(), np.array([0.0]), 0.0, 1.0, settings)
    assert br.status is Status.COMPLETED
    assert np.allclose(br.x[:, 0], br.lam, atol=1e-14)
    ds = np.diff(br.s)
    largest = np.maximum.accumulate(ds)
    past = np.flatnonzero(br.lam[:-1] >= 0.6)[:-1]  # steps out of the pothole (not the landing one)
    ratio = ds[past + 1] / ds[past]
    growing = ratio > 1.0 + 1e-12  # below the max_lam_step cap
    low = ds[past] < REGROWTH_BELOW * largest[past]
    assert low[growing].any() and (~low[growing]).any()
    assert ratio[growing & low] == pytest.approx(2.0 ** regrowth, rel=1e-12)
    assert ratio[growing & ~low] == pytest.approx(2.0 ** 0.5, rel=1e-12)


def test_faster_regrowth_takes_fewer_steps_past_a_pothole():
    """From lam = 0.6 to 1: 17 points regrowing by 2 ** 0.5, 14 by 2 (measured)."""
    n = {}
    for e in (0.5, 1.0):
        br = continue_branch(Pothole(), np.array([0.0]), 0.0, 1.0, ContinuationSettings(target_iterations=2,
                                                                                         step_regrowth=e))
        n[e] = int(np.sum(br.lam >= 0.6))
    assert n[1.0] < n[0.5]


class Corner:
    """R = x - sqrt((lam - 1/2)^2 + eps^2): two straight lines joined by a corner of radius
    ``eps``, where the tangent turns by pi / 2 within a few ``eps`` of arclength, as a
    full-ring path does where a contact sets in. The angle rule cuts the steps there."""

    eps = 1e-3

    def evaluate(self, X, lam):
        q = math.sqrt((lam - 0.5) ** 2 + self.eps ** 2)
        return Evaluation(np.array([X[0] - q]), np.array([[1.0]]), np.array([-(lam - 0.5) / q]))


class ExplainedCorner(Corner):
    """:class:`Corner` whose problem says where its corner is (``explains``: whether it does)
    and counts its evaluations."""

    def __init__(self, explains: bool):
        self.explains = explains
        self.evaluations = 0

    def evaluate(self, X, lam):
        self.evaluations += 1
        return super().evaluate(X, lam)

    def corner_explained(self, x0, lam0, x1, lam1):
        return self.explains and (lam0 - 0.5) * (lam1 - 0.5) <= 0.0


def test_a_corner_the_problem_explains_is_stepped_over_instead_of_halved_towards():
    """A converged step that turned by more than twice ``max_tangent_angle`` is accepted when
    the problem explains a corner between its ends (``corner_explained``); then the path
    crosses the corner in one step, on the solution, with fewer evaluations. A problem that
    explains nothing follows the same path, bit for bit, as one without the method."""
    settings = ContinuationSettings(target_iterations=4, max_lam_step=0.04, max_tangent_angle=0.15)
    runs = {}
    for explains in (False, True):
        problem = ExplainedCorner(explains)
        runs[explains] = (continue_branch(problem, np.array([0.5]), 0.0, 1.0, settings), problem.evaluations)
    plain = continue_branch(Corner(), np.array([0.5]), 0.0, 1.0, settings)
    assert np.array_equal(runs[False][0].lam, plain.lam) and np.array_equal(runs[False][0].x, plain.x)
    explained, evaluations = runs[True]
    assert explained.status is Status.COMPLETED
    assert evaluations < 0.8 * runs[False][1]
    q = np.sqrt((explained.lam - 0.5) ** 2 + Corner.eps ** 2)
    assert np.max(np.abs(explained.x[:, 0] - q)) <= settings.tolerance
    t = np.column_stack([explained.tangent_x, explained.tangent_lam])
    angle = np.arccos(np.clip(np.sum(t[1:] * t[:-1], axis=1), -1.0, 1.0))
    across = (explained.lam[1:] - 0.5) * (explained.lam[:-1] - 0.5) <= 0.0
    assert across.sum() == 1 and angle[across][0] > 2 * settings.max_tangent_angle  # in one step
    assert np.all(angle[~across] <= 2 * settings.max_tangent_angle)


def test_a_regrowth_limit_lets_the_tangent_set_the_step_while_regrowing():
    """With ``regrowth_limit`` above 2, a step below ``REGROWTH_BELOW`` times the largest
    one, whose Newton needed fewer iterations than its target, is scaled by
    ``max_tangent_angle / angle`` (the turn it made; at most the limit, at least 1/2);
    elsewhere, and by default, the Newton effort sets it (at most 2). Round the corner the
    path then needs fewer points and turns less per step."""
    from ringfold.continuation import REGROWTH_BELOW

    base = ContinuationSettings(target_iterations=4, max_lam_step=0.04, max_tangent_angle=0.15)
    points, turn = {}, {}
    for limit in (2.0, 8.0):
        br = continue_branch(Corner(), np.array([0.5]), 0.0, 1.0, dataclasses.replace(base, regrowth_limit=limit))
        assert br.status is Status.COMPLETED
        t = np.column_stack([br.tangent_x, br.tangent_lam])
        angle = np.arccos(np.clip(np.sum(t[1:] * t[:-1], axis=1), -1.0, 1.0))
        ds = np.diff(br.s)
        largest = np.maximum.accumulate(ds)
        k = np.arange(len(ds) - 1)
        ratio = ds[k + 1] / ds[k]
        its = np.maximum(br.iterations[k + 1], 1)
        low = (ds[k] < REGROWTH_BELOW * largest[k]) & (its < base.target_iterations)
        by_angle = base.max_tangent_angle / angle[k]
        newton = (base.target_iterations / its) ** base.step_regrowth
        expected = np.where(low & (limit > 2.0), np.minimum(limit, by_angle),
                            np.minimum(2.0, np.where(angle[k] > base.max_tangent_angle,
                                                     np.minimum(newton, by_angle), newton)))
        expected = np.maximum(0.5, expected)
        # the planned step, capped by max_lam_step (with the tangent it starts from) and
        # max_step, and halved m times if refused: ratio = planned / 2^m
        cap = np.minimum(base.max_lam_step / np.abs(br.tangent_lam[k + 1]), base.max_step) / ds[k]
        planned = np.minimum(expected, cap)
        inner = br.lam[k + 2] < 1.0  # not the landing step
        halvings = np.log2(planned[inner] / ratio[inner])
        assert halvings == pytest.approx(np.round(halvings), abs=1e-9) and halvings.min() > -1e-9
        assert (low[inner] & (np.round(halvings) == 0) & (expected[inner] < cap[inner])).sum() >= 5
        points[limit], turn[limit] = len(br.lam), angle.max()
        assert turn[limit] <= 2 * base.max_tangent_angle
    assert points[8.0] < points[2.0] and turn[8.0] < turn[2.0]


def test_a_reference_step_carries_the_regrowth_into_a_restarted_run():
    """A run started with a short step and ``reference_step`` (the largest step of the
    path before it) regrows at once by the limit (a straight path: the tangent does not
    turn), as the same run within one piece would; without it the first steps grow by the
    Newton effort's ``(2 / 1) ** 0.5``."""
    settings = ContinuationSettings(target_iterations=2, max_lam_step=0.5, max_step=1.0, initial_step=1e-4,
                                    regrowth_limit=8.0)
    ratios = {}
    for reference in (0.0, 0.5):
        br = continue_branch(Pothole(a=2.0, b=3.0), np.array([0.0]), 0.0, 1.0,
                             dataclasses.replace(settings, reference_step=reference))
        assert br.status is Status.COMPLETED
        ratios[reference] = np.diff(br.s)[1:3] / np.diff(br.s)[:2]
    assert ratios[0.5] == pytest.approx([8.0, 8.0], rel=1e-12)
    assert ratios[0.0] == pytest.approx([2.0 ** 0.5, 2.0 ** 0.5], rel=1e-12)
    with pytest.raises(ValueError, match="reference_step"):
        ContinuationSettings(reference_step=-1.0)


@pytest.mark.parametrize("value", [0.0, -1.0, math.nan])
def test_bad_regrowth(value):
    with pytest.raises(ValueError, match="step_regrowth"):
        ContinuationSettings(step_regrowth=value)


class Wall:
    """R = x - lam (the branch x = lam), with a wall at x = 0.8 the problem admits no
    update through: ``admissible_fraction`` lets an update close at most half the distance
    left to the wall. Records every x evaluated."""

    wall = 0.8

    def __init__(self):
        self.seen = []

    def evaluate(self, X, lam):
        self.seen.append(float(X[0]))
        return Evaluation(np.array([X[0] - lam]), np.array([[1.0]]), np.array([-1.0]))

    def admissible_fraction(self, x, lam, dx, dlam):
        if dx[0] <= 0.0:
            return 1.0
        return min(1.0, 0.5 * (self.wall - x[0]) / dx[0])


def test_an_admissible_fraction_keeps_every_update_short_of_the_wall():
    """The predictor and every Newton update are scaled by the problem's fraction: no
    evaluated point reaches the wall, and the path creeps up to it with ever shorter
    steps (until its step budget runs out), every point converged."""
    pb = Wall()
    br = continue_branch(pb, np.array([0.0]), 0.0, 1.0, ContinuationSettings(max_steps=40))
    assert br.status is Status.MAX_STEPS  # its steps shrink towards the wall
    assert max(pb.seen) < Wall.wall
    assert Wall.wall - 0.05 < br.lam[-1] < Wall.wall
    assert np.allclose(br.x[:, 0], br.lam, atol=1e-10)
    # fixed-parameter Newton too: from 0 towards x = 1 its first update stops half-way to
    # the wall (0.4), the second half-way again (0.6)
    for iterations, x in ((1, 0.4), (2, 0.6)):
        out = newton(pb, np.array([0.0]), 1.0, max_iterations=iterations)
        assert not out.converged and out.x[0] == pytest.approx(x, rel=1e-14)


class Renumbered(Blowup):
    """Blowup, asking its caller to restart once it has failed."""

    def __init__(self):
        self.failed = False
        self.calls = 0

    def evaluate(self, X, lam):
        self.calls += 1
        ev = super().evaluate(X, lam)
        self.failed = self.failed or not np.all(np.isfinite(ev.residual))
        return ev

    def restart_requested(self):
        return self.failed


def test_a_restart_request_ends_the_run_at_the_first_failure():
    """A problem that asks for a restart after a failed step ends the run there, with the
    converged part kept, instead of halving the step to its minimum (which Blowup, without
    the request, does: about 20 more evaluations)."""
    pb = Renumbered()
    br = continue_branch(pb, np.array([0.0]), 0.0, 1.0)
    assert br.status is Status.STEP_TOO_SMALL and "restart" in br.message
    assert br.lam.max() <= 0.5 and np.allclose(br.x[:, 0], br.lam)
    plain = continue_branch(Blowup(), np.array([0.0]), 0.0, 1.0)
    assert br.evaluations < plain.evaluations - 10
    assert len(br) < len(plain)
