"""The rod model against physics: analytic limits, invariants, convergence (SPEC 6)."""

import math

import numpy as np
import pytest

from ringfold.testing import check_path_invariants
from ringfold import (CircleRing, FoldState, Material, PolygonRing, RodOptions, Section, Stiffness, SymmetricEnd,
                      fold, summarize)
from ringfold.rod.model import QuarterRodProblem
from ringfold.studies.catalog import SPEC_SINGLE_LAYER_CASES, clamp_to_admissible
from ringfold.geometry import SizeConvention

SPEC_CASES = [(n, clamp_to_admissible(n, c, SizeConvention.SOURCE)[0]) for n, cs in SPEC_SINGLE_LAYER_CASES.items()
              for c in cs]


def test_circle_folds_into_three_covered_circle(folded):
    result, s = folded(None)
    check_path_invariants(result)
    alpha = result.stiffness.alpha
    # SPEC 6: U_bar = 4 pi alpha, packing 1/9, zero moment; RK4 at the default mesh is
    # ~1e-6 accurate, the Hermite-refined outline ~1e-4: 1e-3 is the SPEC's demand
    assert s.energy_at_pi == pytest.approx(4 * math.pi * alpha, rel=1e-5)
    assert s.packing_ratio == pytest.approx(1 / 9, rel=1e-3)
    assert s.loops == 3
    assert abs(s.moment_at_end) < 1e-9
    conf = result.configuration(len(result.path) - 1)
    radius = np.linalg.norm(conf.points, axis=1)
    assert radius == pytest.approx(result.ring.R0 / 3, rel=1e-5)


@pytest.mark.parametrize("sides, c", SPEC_CASES)
def test_force_free_folded_energy(folded, sides, c):
    result, s = folded(sides, c)
    assert result.status.ok
    check_path_invariants(result)
    # SPEC 6: U_bar(pi) = 8 pi^2 alpha R0 / L_ring exactly; discretization error ~3e-5 at most
    assert s.energy_at_pi == pytest.approx(8 * math.pi**2 * result.stiffness.alpha / result.ring_length_bar, rel=1e-4)
    assert abs(s.moment_at_end) < 1e-8
    # force-free folded state: k1 - k1_0 = +-4 pi R0 / L_ring everywhere, k2 = k3 = 0
    y = result.model_data["quarter_states"][-1]
    offset = 4 * math.pi / result.ring_length_bar
    k10 = np.array([seg.curvature * result.ring.R0 for seg in result.ring.quarter_segments()])
    k10 = k10[result.model_data["quarter_node_segment"]]
    assert np.abs(np.abs(y[:, 3] - k10) - offset).max() < 1e-4 * offset
    assert np.abs(y[:, 4:6]).max() < 1e-4
    # the same in the full-ring curvatures away from joints
    for kind in {seg.kind for seg in result.ring.segments}:
        mask = result.nodes_of_kind(kind)
        k10_full = np.array([seg.curvature * result.ring.R0 for seg in result.ring.segments])[result.node_segment]
        dk = np.abs(result.curvature_bar[-1][mask, 0] - k10_full[mask])
        assert np.abs(dk - offset).max() < 1e-4 * offset


@pytest.mark.parametrize("sides, c", [(6, 0.0), (6, -1.8), (8, 2.0), (None, 0.0)])
def test_work_conjugacy(folded, sides, c):
    result, _ = folded(sides, c)
    p = result.path
    # pointwise, from the stored derivatives along the path: dU/ds = 4 M dtheta/ds; the
    # discrete energy quadrature and the moment agree to the RK4 error (~1e-6)
    scale = np.abs(p.denergy_ds).max()
    assert np.abs(p.denergy_ds - 4 * p.moment_bar * p.dtheta_ds).max() < 1e-5 * scale
    # integral form, independent of the derivatives: U(theta) = 4 int_0^theta M dtheta,
    # trapezoid rule over steps <= 0.05 rad with curvature of M ~ 10: error ~ 1e-3 of U
    U_int = np.concatenate([[0.0], np.cumsum(2 * (p.moment_bar[1:] + p.moment_bar[:-1]) * np.diff(p.theta))])
    assert np.abs(U_int - p.energy_bar).max() < 2e-3 * p.energy_bar.max()


@pytest.mark.parametrize("sides, c", [(6, 0.0), (6, -1.8), (8, 0.0), (None, 0.0)])
def test_bistable_rings_have_minima_at_0_and_pi(folded, sides, c):
    result, s = folded(sides, c)
    assert s.bistable
    assert s.stable_states[0] == 0.0 and s.stable_states[-1] == pytest.approx(math.pi, abs=1e-12)
    p = result.path
    i_pi = len(p) - 1
    assert p.energy_bar[i_pi] < p.energy_bar[i_pi - 1]  # energy falls into pi: a minimum there
    assert abs(p.energy_bar[0]) < 1e-12  # flat and stress-free (up to round-off)
    assert p.energy_bar[1] > 1e3 * abs(p.energy_bar[0])
    # between the minima lies the barrier, at the downward zero crossing of M
    assert s.saddle_energy > max(p.energy_bar[0], p.energy_bar[-1])
    # SPEC's barrier: the largest energy on the path between the states minus the state's own; the
    # saddle is Hermite-refined between path points, so it matches the sampled maximum to the step size
    assert s.saddle_energy == pytest.approx(float(np.max(p.energy_bar)), rel=1e-3)
    # the barriers are heights over the two stable ends, not the saddle's energy
    assert s.barrier_to_fold == pytest.approx(s.saddle_energy - p.energy_bar[0], abs=1e-12)
    assert s.barrier_to_unfold == pytest.approx(s.saddle_energy - p.energy_bar[-1], abs=1e-12)
    assert 0 < s.barrier_to_unfold < s.barrier_to_fold


def test_straight_hexagon_matches_source_study(folded):
    _, s = folded(6, 0.0)
    # source study (3D FE): three fully overlapping loops, packing 10.6 %; issue: within 0.5 points
    assert s.state is FoldState.FOLDABLE
    assert s.loops == 3
    assert abs(s.packing_ratio - 0.106) < 0.005
    assert not s.straight_sides


def test_concave_hexagon_folds_into_straight_loops(folded):
    _, s = folded(6, -1.8)
    assert s.state is FoldState.FOLDABLE and s.loops == 3
    assert s.straight_sides
    assert s.extra["side_curvature_ratio"] < 0.1


def test_path_stable_under_angle_control_for_hexagon(folded):
    result, _ = folded(6, 0.0)
    # no fold in theta and no branch point: the symmetric path stays stable under angle control
    assert not result.special_points
    assert np.all(result.path.stability_parity == 0)
    assert np.all(result.path.dtheta_ds > 0)


def test_deployed_state_is_the_geometry(folded):
    result, _ = folded(6, -1.0)
    conf = result.configuration(0)
    ring = result.ring
    assert abs(result.path.energy_bar[0]) < 1e-12
    # every node lies on the exact arcs of the deployed ring: compare with the natural
    # curvature (the rod's k1 equals k1_0) and the positions with a dense sampling
    import shapely

    _, pts_geo, _ = ring.centreline(spacing=ring.R0 / 5000, max_turning=1e-3)
    outline = shapely.LinearRing(pts_geo[:, 1:])
    d = shapely.distance(outline, shapely.points(conf.points[:, 1:]))
    # chord error of the dense outline ~ h^2 / (8 rc) = 1e-9 R0; RK4 positions ~1e-8 R0
    assert np.abs(conf.points[:, 0]).max() < 1e-12
    assert d.max() < 1e-7 * ring.R0
    k10 = np.array([seg.curvature * ring.R0 for seg in ring.segments])
    inside = np.zeros(len(result.node_s), bool)
    for kind in {seg.kind for seg in ring.segments}:
        inside |= result.nodes_of_kind(kind)
    assert inside.sum() > 0.8 * len(inside)
    assert np.allclose(result.curvature_bar[0][inside, 0], k10[result.node_segment][inside], atol=1e-10)
    assert np.allclose(result.curvature_bar[0][:, 1:], 0.0, atol=1e-10)


def test_full_ring_reconstruction_is_consistent(folded):
    result, _ = folded(6, 0.0)
    for i in (len(result.path) // 2, len(result.path) - 1):
        conf = result.configuration(i)
        F = conf.frames
        assert np.abs(np.einsum("nij,nkj->nik", F, F) - np.eye(3)).max() < 1e-6
        assert np.linalg.det(F).min() > 0.999999
        # e3 is the tangent: compare with the chord direction of neighbouring nodes
        chord = np.roll(conf.points, -1, axis=0) - conf.points
        chord /= np.linalg.norm(chord, axis=1)[:, None]
        mid_t = F[:, 2] + np.roll(F[:, 2], -1, axis=0)
        mid_t /= np.linalg.norm(mid_t, axis=1)[:, None]
        assert np.einsum("ij,ij->i", chord, mid_t).min() > 1 - 1e-5
        # the ring closes and keeps its length (inextensible)
        assert np.linalg.norm(conf.points[0] - conf.points[-1]) < 0.06 * result.ring.R0  # one node step
        seg_len = np.linalg.norm(np.roll(conf.points, -1, axis=0) - conf.points, axis=1).sum()
        assert seg_len == pytest.approx(result.ring.length, rel=2e-3)


def test_rotation_symmetry_maps_A_to_B(folded):
    result, _ = folded(6, 0.0)
    conf = result.configuration(len(result.path) // 2)
    n = len(conf.points)
    rotated = conf.points * np.array([1.0, -1.0, -1.0])
    assert np.allclose(np.roll(rotated, n // 2, axis=0), conf.points, atol=1e-12)


def test_invariance_to_R0_after_normalization():
    a = fold(PolygonRing(6, -1.0, R0=0.2, corner_radius=5e-3), Section(0.5e-3, 2e-3))
    b = fold(PolygonRing(6, -1.0, R0=1.0, corner_radius=25e-3), Section(1e-3, 4e-3), Material(70e9, 0.3))
    # identical normalized problem (same c, rc/R0, h/t, nu): identical normalized answers
    assert np.allclose(a.path.theta, b.path.theta, atol=1e-10)
    assert np.allclose(a.path.moment_bar, b.path.moment_bar, atol=1e-10)
    assert np.allclose(a.path.energy_bar, b.path.energy_bar, atol=1e-10)
    # dimensional moments scale with GJ / R0
    ratio = (a.stiffness.GJ / 0.2) / (b.stiffness.GJ / 1.0)
    assert np.allclose(a.moment, b.moment * ratio, rtol=1e-9, atol=1e-15)


def test_force_free_solution_satisfies_literal_conditions_and_rank_loss(folded):
    result, _ = folded(6, 0.0)
    st = result.stiffness
    literal = QuarterRodProblem(result.ring, st.alpha, st.beta, RodOptions(symmetric_end=SymmetricEnd.LITERAL))
    free = QuarterRodProblem(result.ring, st.alpha, st.beta)
    from ringfold.continuation import newton

    X = result.model_data["unknowns"]
    # N = 0 solutions satisfy the literal SPEC 3 conditions too (same unknowns, same mesh)
    for x, th in zip(X, result.path.theta):
        assert np.abs(literal.evaluate(x, th).residual).max() < 1e-9
    phi = 2 * np.arctan2(X[:, 12], X[:, 9])  # rotation of the section at S about its tangent
    i = int(np.flatnonzero(np.diff(np.sign(phi - math.pi / 2)))[0])

    def solution(theta, guess):
        out = newton(free, guess, theta, tolerance=1e-12)
        assert out.converged
        return out.x

    # locate the path point where the section at S has turned by exactly 90 degrees
    lo, hi, x = result.path.theta[i], result.path.theta[i + 1], X[i]
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        x = solution(mid, x)
        if 2 * math.atan2(x[12], x[9]) < math.pi / 2:
            lo = mid
        else:
            hi = mid
    cond_90 = np.linalg.cond(literal.evaluate(x, mid).jac_x)
    cond_ref = np.linalg.cond(literal.evaluate(X[5], result.path.theta[5]).jac_x)
    # SPEC 7: the literal Jacobian loses rank there (finite only through the bisection's
    # 1e-12 bracket); the force-free conditions stay regular
    assert cond_90 > 1e6 * cond_ref
    assert np.linalg.cond(free.evaluate(x, mid).jac_x) < 1e3 * cond_ref


@pytest.mark.slow
@pytest.mark.parametrize("sides, c", [(6, 0.0), (6, -1.8)])
def test_convergence_under_refinement(sides, c):
    """Peak moment and U(pi) converge at the RK4 order; the packing ratio at >= 2."""
    ring = PolygonRing(sides, c)
    factors = [0.5, 1, 2, 4, 8]
    vals = []
    for f in factors:
        s = summarize(fold(ring, options=RodOptions().refined(f)))
        vals.append((s.peak_moment, s.energy_at_pi, s.packing_ratio))
    vals = np.array(vals)
    err = np.abs(vals[:-1] - vals[-1])  # against the finest mesh
    orders = np.log2(err[:-2] / err[1:-1])  # exclude the last pair (reference too close)
    print(f"\nobserved orders (peak, U(pi), packing) for {sides}-gon c={c}:\n{orders}")
    assert np.all(orders[:, 0] > 3.3) and np.all(orders[:, 1] > 3.3)  # RK4: 4
    assert np.all(orders[:, 2] > 1.6)  # outline and noding: about 2
    # the default mesh is within 1e-5 of the converged values
    assert abs(vals[1, 0] - vals[-1, 0]) < 1e-5 * vals[-1, 0]


def test_independent_of_continuation_steps():
    ring = PolygonRing(6, 0.0)
    from ringfold import ContinuationSettings
    a = summarize(fold(ring))
    b = summarize(fold(ring, continuation=ContinuationSettings(max_lam_step=0.013, initial_step=0.01)))
    # same discrete equations; only the path sampling differs: the Hermite-refined peak
    # agrees to its interpolation error (~1e-7; the peak value is insensitive to the
    # location), its theta to the O(h^3) error of the Hermite derivative (~1e-4 rad for
    # steps of 0.05 rad), and U(pi) to the Newton tolerance
    assert b.peak_moment == pytest.approx(a.peak_moment, rel=1e-6)
    assert b.theta_at_peak == pytest.approx(a.theta_at_peak, abs=1e-4)
    assert b.energy_at_pi == pytest.approx(a.energy_at_pi, rel=1e-10)


@pytest.mark.parametrize("sides", [3, 5, 7])
def test_odd_polygons_are_rejected_by_the_rod_model(sides):
    with pytest.raises(ValueError, match="even number of sides"):
        fold(PolygonRing(sides, 0.0))


def test_alpha_beta_enter_as_documented():
    st = Stiffness(Section(), Material())
    pb = QuarterRodProblem(PolygonRing(6, 0.0), st.alpha, st.beta)
    assert pb.alpha == st.alpha and pb.beta == st.beta
    # quarter length and natural curvatures are normalized by R0
    assert 4 * pb.lengths.sum() == pytest.approx(PolygonRing(6, 0.0).length / 0.2, rel=1e-14)


# --- the compiled pieces of a fast fold agree with their references --------------------------
@pytest.mark.parametrize("end", [SymmetricEnd.FORCE_FREE, SymmetricEnd.LITERAL])
def test_residual_alone_is_the_residual_of_evaluate(end):
    problem = QuarterRodProblem(PolygonRing(8, 1.3), 1.4, 0.8, RodOptions(symmetric_end=end))
    rng = np.random.default_rng(5)
    for _ in range(5):
        X = problem.deployed_guess() + 0.05 * rng.standard_normal(problem.size)
        theta = float(rng.uniform(0.0, math.pi))
        assert np.array_equal(problem.residual(X, theta), problem.evaluate(X, theta).residual)


def test_states_of_many_points_and_the_compiled_full_ring(folded):
    from ringfold.rod.solve import full_ring

    result, _ = folded(6, -1.0)
    problem = QuarterRodProblem(result.ring, result.stiffness.alpha, result.stiffness.beta)
    X = np.asarray(result.model_data["unknowns"])
    many = problem.states_many(X)
    assert all(np.array_equal(many[k], problem.states(X[k])) for k in (0, len(X) // 2, len(X) - 1))
    node_s = result.model_data["quarter_node_s"]
    for a, b in zip(full_ring(many, node_s, result.ring.R0, compiled=True),
                    full_ring(many, node_s, result.ring.R0, compiled=False)):
        assert a.shape == b.shape and np.max(np.abs(a - b)) <= 1e-15


@pytest.mark.parametrize("sides, c", [(6, 0.0), (6, -1.8), (8, 2.0), (None, 0.0)])
def test_chord_corrector_fold_agrees_with_the_original_algorithm(sides, c):
    from ringfold import ContinuationSettings

    ring = CircleRing() if sides is None else PolygonRing(sides, c)
    new = fold(ring)
    old = fold(ring, continuation=ContinuationSettings(corrector="newton", predictor="tangent"))
    assert new.status.ok and old.status.ok
    a, b = summarize(new), summarize(old)
    # the same discrete equations and step limits: the points differ only where they land
    assert a.peak_moment == pytest.approx(b.peak_moment, rel=1e-5)
    assert a.theta_at_peak == pytest.approx(b.theta_at_peak, abs=2e-4)
    assert a.energy_at_pi == pytest.approx(b.energy_at_pi, rel=1e-10)
    assert a.packing_ratio == pytest.approx(b.packing_ratio, rel=1e-6)
    assert a.loops == b.loops and a.state == b.state
    assert np.max(new.path.residual_norm) <= 1e-10
    assert abs(len(new.path) - len(old.path)) <= 5


@pytest.mark.parametrize("sides, c", [(6, 0.0), (8, 2.0)])
def test_compiled_chord_iterates_equal_the_engines_python_loop(sides, c, monkeypatch):
    """The rod's compiled corrector runs the engine's chord arithmetic: the same path bit for bit."""
    ring = PolygonRing(sides, c)
    calls = []
    chord = QuarterRodProblem.chord_correct
    monkeypatch.setattr(QuarterRodProblem, "chord_correct", lambda self, *a: calls.append(1) or chord(self, *a))
    compiled = fold(ring)
    assert len(calls) >= len(compiled.path) - 2  # the compiled iterates corrected (nearly) every step
    monkeypatch.delattr(QuarterRodProblem, "chord_correct")
    python_loop = fold(ring)
    assert compiled.status.ok and len(compiled.path) == len(python_loop.path)
    for name in ("theta", "moment_bar", "energy_bar", "residual_norm"):
        assert np.array_equal(getattr(compiled.path, name), getattr(python_loop.path, name)), name
    assert np.array_equal(compiled.model_data["unknowns"], python_loop.model_data["unknowns"])
