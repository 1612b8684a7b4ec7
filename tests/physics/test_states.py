"""Stable states of free rings (SPEC 8): covered circles, thresholds, the convex hexagon,
re-convergence, and the two models' agreement."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ringfold.der.free import (
    configuration_from_curve,
    shifted_curvature_seed,
    solve_state,
    state_eigenvalues,
)
from ringfold.geometry import CircleRing, PolygonRing
from ringfold.results import Model
from ringfold.section import Material, Section, Stiffness
from ringfold.states.catalog import state_catalog
from ringfold.states.der import covered_circle_state, free_ring_problem
from ringfold.states.state import Stability
from ringfold.states.thresholds import cover_stability, stability_threshold

SECTION, MATERIAL = Section(), Material()
STIFFNESS = Stiffness(SECTION, MATERIAL)


def force_free_energy(ring_length_bar: float, extra_turns: int, alpha: float = STIFFNESS.alpha) -> float:
    """``U_bar`` of the natural curvature shifted by ``2 pi extra_turns / L`` (SPEC 6, 8)."""
    shift = 2.0 * math.pi * extra_turns / ring_length_bar
    return 0.5 * alpha * shift**2 * ring_length_bar


@pytest.mark.parametrize("layers, covers", [(1, 1), (1, 3), (1, 5), (2, 2), (2, 4)])
def test_reachable_covered_circles_are_equilibria_of_the_free_ring(layers, covers):
    ring = CircleRing(layers=layers)
    problem = free_ring_problem(ring, SECTION, MATERIAL, nodes=240 * layers)
    z, gap = shifted_curvature_seed(problem, covers - layers)
    assert problem.wrap_sign_of(z.reshape(problem.N, 7)[:, 3:]) > 0
    if layers == 1:
        # the exact k-cover is the discrete equilibrium up to the quaternion gauge: Newton only
        # rescales the quaternions (the energy is homogeneous in their norms), shape and frames stay
        solution = solve_state(problem, problem.pin(z))
        assert solution.converged and solution.iterations <= 4 and gap < 1e-12
        seed = z.reshape(problem.N, 7)
        found = problem.full_vector(solution.u, 0.0).reshape(problem.N, 7)
        norms = np.linalg.norm(found[:, 3:], axis=1)
        assert np.abs(found[:, :3] - seed[:, :3]).max() < 1e-6
        assert np.abs(found[:, 3:] / norms[:, None] - seed[:, 3:]).max() < 1e-6
        assert np.abs(norms - 1.0).max() < 1e-3
    state = covered_circle_state(ring, SECTION, MATERIAL, covers=covers, nodes=240 * layers)
    assert state.configuration.path.residual_norm[0] < 1e-7
    assert state.planar == (layers == 1) or state.shape.planarity < 0.05
    assert round(abs(state.shape.turning_number)) == covers
    if layers == 1:
        expected = force_free_energy(problem.ring_length_bar, covers - 1)
        assert state.energy_bar == pytest.approx(expected, rel=5e-3, abs=1e-9)


@pytest.mark.parametrize("layers, covers", [(1, 2), (1, 4), (2, 1), (2, 3)])
def test_covers_of_the_other_frame_class_are_refused(layers, covers):
    with pytest.raises(ValueError, match="cannot reach"):
        covered_circle_state(CircleRing(layers=layers), SECTION, MATERIAL, covers=covers, nodes=120 * layers)


def test_covered_circle_energy_converges_at_second_order():
    ring = CircleRing()
    errors = []
    for nodes in (120, 240, 480):
        state = covered_circle_state(ring, SECTION, MATERIAL, covers=3, nodes=nodes)
        exact = force_free_energy(state.configuration.ring.length / ring.R0, 2)
        errors.append(abs(state.energy_bar - exact))
    rates = [math.log2(a / b) for a, b in zip(errors, errors[1:])]
    assert all(1.8 < r < 2.2 for r in rates), rates


def test_the_catalog_of_a_circle_lists_only_reachable_states():
    catalog = state_catalog(CircleRing())
    loops = {s.loops for s in catalog.states if s.planar}
    assert loops and all(n % 2 == 1 for n in loops), loops
    three = [s for s in catalog.states if s.loops == 3 and s.stability is Stability.STABLE]
    assert len(three) == 1 and three[0].energy_bar < 12.0


def test_the_three_covered_circle_is_stable_for_both_models_and_matches_dM_dtheta_at_pi():
    rod = cover_stability(Model.ROD, SECTION, STIFFNESS.alpha)
    der = covered_circle_state(CircleRing(), SECTION, MATERIAL, covers=3)
    assert rod > 0.0, "dM/dtheta at theta = pi on the folding path"
    assert der.stability is Stability.STABLE and der.lowest_eigenvalues[0] > 0.0


@pytest.mark.slow
@pytest.mark.parametrize("aspect", [2.0, 4.0, 8.0])
def test_both_models_locate_the_loss_of_stability_of_the_three_covered_circle_within_one_percent(aspect):
    rod = stability_threshold(Model.ROD, aspect, alphas=np.linspace(0.4, 1.2, 9))
    der = stability_threshold(Model.DER, aspect, alphas=np.linspace(0.4, 1.2, 9), der_nodes=480)
    assert abs(rod.alpha - der.alpha) <= 0.01 * rod.alpha, (rod.alpha, der.alpha)
    # an isotropic strip reaches the threshold only below nu = 0.5 (h/t = 8 needs its own G)
    assert rod.isotropic == (rod.poisson_ratio < 0.5)
    # below the threshold the rod's indicator is positive, above it negative (a sign change, not a touch)
    assert any(v > 0 for a, v in rod.scanned if a < rod.alpha) and any(v < 0 for a, v in rod.scanned if a > rod.alpha)


@pytest.mark.slow
def test_the_convex_hexagon_c3_has_a_stable_three_loop_state_continued_from_the_folding_path():
    from ringfold.continuation import ContinuationSettings, continue_branch
    from ringfold.rod.model import QuarterRodProblem
    from ringfold.states.families import follow_state_in_curvature
    from ringfold.states.rod import rod_states

    ring = PolygonRing(6, 3.0)
    catalog = state_catalog(ring)
    three = [s for s in catalog.states if s.loops == 3 and s.stability is Stability.STABLE]
    assert three, [s.label for s in catalog.states]
    low = min(three, key=lambda s: s.energy_bar)
    assert low.model is Model.DER and all(v > 0 for v in low.lowest_eigenvalues)
    # the folding path at c = 3 ends in the inverted ring, not three loops (the source study)
    path_end = [s for s in catalog.states if any("rod model: zero of the moment on the folding path at theta = 3.14"
                                                 in r for r in s.found_by)]
    assert [s.loops for s in path_end] == [1]

    # at c = 2.4 the folding path ends in three loops; that state, followed in c, is the
    # three-loop state of c = 3: force-free all the way (U = 8 pi^2 alpha R0 / L), no fold
    start = PolygonRing(6, 2.4)
    end_state = rod_states(start)[0][-1].state
    assert end_state.loops == 3 and end_state.theta == pytest.approx(math.pi)
    family = follow_state_in_curvature(start, STIFFNESS.alpha, STIFFNESS.beta,
                                       end_state.configuration.model_data["unknowns"][0], end_state.theta, 3.0)
    assert family.curvature[-1] == pytest.approx(3.0) and family.folds == ()
    for c, U in zip(family.curvature[::10], family.energy_bar[::10]):
        L_bar = PolygonRing(6, float(c)).length / ring.R0
        assert U == pytest.approx(force_free_energy(L_bar, 2), rel=1e-5)
    assert family.energy_bar[-1] == pytest.approx(low.energy_bar, rel=1e-3)  # the models agree

    # in theta, at c = 3, the three-loop state's own branch turns back before the flat ring
    problem = QuarterRodProblem(ring, STIFFNESS.alpha, STIFFNESS.beta)
    y = family.branch.x[-1]
    branch = continue_branch(problem, y[:-1], float(y[-1]), 0.0, ContinuationSettings(), parameter_name="theta")
    assert branch.lam.min() > 1.0 and any(p.kind.value == "turning_point" for p in branch.special_points)


@pytest.mark.slow
@pytest.mark.parametrize("ring", [PolygonRing(6, 0.0), PolygonRing(6, 3.0), PolygonRing(8, 0.0), CircleRing()],
                         ids=["hexagon c=0", "hexagon c=3", "octagon c=0", "circle"])
def test_states_reconverge_and_the_two_models_agree_on_the_states_both_find(ring):
    catalog = state_catalog(ring)
    shared = [s for s in catalog.states if len(s.model_energies) == 2]
    assert shared, "no state found by both models"
    for s in shared:
        energies = dict(s.model_energies)
        assert energies[Model.ROD] == pytest.approx(energies[Model.DER], rel=1e-3, abs=1e-9), s.label
    for s in catalog.states:
        if s.stability is Stability.STABLE and s.model is Model.DER:
            assert min(s.lowest_eigenvalues) > 0.0
    # every full-ring state is found again from a perturbed start: its frames turned by a
    # smooth field of 1e-4 rad about a fixed axis, the centreline rebuilt along them
    problem = free_ring_problem(ring, SECTION, MATERIAL)
    for s in [s for s in catalog.states if s.model is Model.DER]:
        cfg = s.configuration
        phase = 2.0 * np.pi * cfg.node_s / ring.length
        angle = 1e-4 * (np.sin(phase) + 0.5 * np.cos(3 * phase + 1.0))
        axis = np.array([0.48, 0.6, 0.64])
        frames = np.einsum("nij,njk->nik", cfg.frames[0], np.stack([_rotation(axis, a).T for a in angle]))
        z, sign = configuration_from_curve(problem, cfg.node_s, cfg.points[0], frames,
                                           s_offset=ring.loading_points[0].s)
        again = solve_state(problem, problem.pin(z))
        assert sign > 0 and again.converged, s.label
        assert again.energy_bar == pytest.approx(s.energy_bar, rel=1e-8, abs=1e-12), s.label
        eigenvalues = state_eigenvalues(problem, again.u)
        # to the solver's tolerance (a circular ring's non-circular state also slides along the
        # ring by a fraction of an edge, which moves its eigenvalues by the discretization)
        assert eigenvalues[0] == pytest.approx(s.lowest_eigenvalues[0], rel=1e-3, abs=1e-6), s.label


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """The rotation matrix by ``angle`` about the unit vector along ``axis`` (Rodrigues)."""
    k = axis / np.linalg.norm(axis)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * K @ K


def test_eigenvalues_in_the_length_metric_converge_under_refinement():
    values = []
    for nodes in (240, 480, 960):
        problem = free_ring_problem(PolygonRing(6, 0.0), SECTION, MATERIAL, nodes)
        z, _ = shifted_curvature_seed(problem, 2)
        solution = solve_state(problem, problem.pin(z))
        values.append(state_eigenvalues(problem, solution.u)[0])
    assert abs(values[2] - values[1]) < 0.5 * abs(values[1] - values[0]) + 1e-4, values
    assert values[2] == pytest.approx(values[1], rel=0.02)
