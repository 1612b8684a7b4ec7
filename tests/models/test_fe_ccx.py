"""Finite elements through CalculiX against the rod model (issue #6); needs ``ccx``.

The fold tests use a coarse mesh (20 mm elements on the sides, the default corners: one
element per 10 deg of turning; 48 B32R elements on the symmetric half of the straight
hexagon, 82 on the concave one) so that they run in CI in about three minutes on one
core; the corners, not the sides, set the accuracy of the folded shape (see the README).
Each ring is folded once (module fixture) and every check reads the stored result.
"""

from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pytest
from click.testing import CliRunner

from ringfold import Material, PolygonRing, Section, Stiffness, fold, summarize
from ringfold.cli import main
from ringfold.fe import FEOptions, ModelPart, calibrate_torsion, solve
from ringfold.fe.calibration import measure_torsional_stiffness
from ringfold.geometry import SegmentKind
from ringfold.results import FoldStatus, Model
from ringfold.testing import check_path_invariants

pytestmark = pytest.mark.skipif(shutil.which("ccx") is None,
                                reason="CalculiX 'ccx' is not on PATH (apt-get install calculix-ccx; .ci/run does)")

#: CI mesh of the fold tests (see the module docstring).
COARSE = dict(element_size=20e-3, increments=90)
COARSE_CLI = ["--element-size", "20", "--increments", "90"]


# --- torsion calibration (fast: two linear runs of a few dozen elements) ---------------

def test_twist_test_measures_the_expanded_beam_and_calibrates_it():
    section, material = Section(), Material()
    GJ = Stiffness(section, material).GJ
    cal = calibrate_torsion(section, material, 2.5e-3)
    # the issue measured GJ_fe = 6018 N mm^2 against 5400 (ratio 1.114) with its own test;
    # an independent measurement of the same element agrees to within 1.5 %
    assert cal.stiffness_ratio == pytest.approx(6018 / 5400, rel=0.015)
    assert cal.GJ == pytest.approx(GJ, rel=1e-15)
    # the premise of the correction, J_fe independent of nu, is checked by a second run: with
    # the effective ratio the beam has GJ to 0.1 % (measured 1e-5; a nu-dependent J_fe would
    # leave an error of the order of the correction, 10 %)
    assert abs(cal.check_error) < 1e-3
    assert 0.3 < cal.poisson_ratio < 0.5


def test_twist_test_removes_the_end_effect():
    section, material = Section(), Material()
    short, single_short = measure_torsional_stiffness(section, material, 2.5e-3, elements=(8, 16))
    long, single_long = measure_torsional_stiffness(section, material, 2.5e-3, elements=(16, 32))
    # two-length difference: the same GJ_fe from 20/40 mm and 40/80 mm strips (to 0.1 %) ...
    assert long == pytest.approx(short, rel=1e-3)
    # ... while the naive 2 U L / twist^2 of one strip carries its ends (more than 1 % off for
    # a 20 mm strip, half as much for 40 mm: the 1/L signature of an end effect)
    assert abs(single_short / short - 1) > 0.01
    assert abs(single_long / short - 1) == pytest.approx(0.5 * abs(single_short / short - 1), rel=0.1)


# --- folds --------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def concave():  # about 90 s of one core
    ring = PolygonRing(6, -1.8)
    result = solve(ring, options=FEOptions(**COARSE))
    return result, summarize(result), summarize(fold(ring))


@pytest.mark.slow
def test_concave_hexagon_agrees_with_the_rod_model(concave):
    result, fe, rod = concave
    assert result.status is FoldStatus.COMPLETED, result.message
    assert result.model is Model.FE
    # issue #6 acceptance: packing ratio within 0.5 points, peak moment within 5 %
    assert abs(100 * (fe.packing_ratio - rod.packing_ratio)) < 0.5
    assert fe.peak_moment == pytest.approx(rod.peak_moment, rel=0.05)
    # the snapping angle is a property of the same curve: within 0.05 rad (3 deg; the FE path
    # is sampled every pi/90 = 0.035 rad)
    assert fe.theta_at_peak == pytest.approx(rod.theta_at_peak, abs=0.05)
    # SPEC 6: the folded state is force-free with U_bar = 8 pi^2 alpha R0 / L_ring; the FE beam
    # is extensible and shearable and its corners are meshed, so 1 % (measured 0.3 %)
    assert fe.energy_at_pi == pytest.approx(fe.energy_at_pi_force_free, rel=0.01)
    assert fe.loops == rod.loops == 3
    assert fe.state is rod.state and fe.bistable
    assert fe.zero_crossings[0] == pytest.approx(rod.zero_crossings[0], abs=0.05)


@pytest.mark.slow
def test_fe_result_is_a_well_formed_fold(concave):
    result, fe, _ = concave
    check_path_invariants(result)  # the invariants every model's path satisfies
    ring, p = result.ring, result.path
    L = ring.length
    # the path: from the flat ring to pi, increasing, the moment vanishing at both ends
    # (mirror symmetry of U about 0 and pi), quasi-static (kinetic energy negligible)
    assert p.theta[0] == 0.0 and p.theta[-1] == pytest.approx(math.pi, abs=1e-12)
    assert np.all(np.diff(p.theta) > 0)
    assert p.moment_bar[0] == 0.0 and p.moment_bar[-1] == 0.0
    assert p.energy_bar[0] == 0.0 and np.all(p.energy_bar[1:] > 0)
    assert result.model_data["max_kinetic_to_strain"] < 1e-3
    # dU/dtheta = 4 M (SPEC 6) holds by construction; check the construction against a plain
    # difference quotient of the stored energy at mid-path
    i = len(p) // 2
    dq = (p.energy_bar[i + 1] - p.energy_bar[i - 1]) / (p.theta[i + 1] - p.theta[i - 1])
    assert 4 * p.moment_bar[i] == pytest.approx(dq, rel=0.02)
    # whole-ring configurations in metres, nodes counterclockwise from A
    n = len(result.node_s)
    assert result.points.shape == (len(p), n, 3) and result.frames.shape == (len(p), n, 3, 3)
    assert result.node_s[0] == 0.0 and np.all(np.diff(result.node_s) > 0) and result.node_s[-1] < L
    assert np.allclose(result.points[0], ring.positions(result.node_s), atol=1e-9)
    # frames orthonormal and right-handed, e3 along the centreline (beam shear is tiny)
    F = result.frames
    assert np.allclose(np.einsum("pnij,pnkj->pnik", F, F), np.eye(3), atol=1e-9)
    assert np.allclose(np.linalg.det(F), 1.0, atol=1e-9)
    chord = np.roll(result.points, -1, axis=1) - result.points
    chord /= np.linalg.norm(chord, axis=2, keepdims=True)
    mid = F[:, :, 2] + np.roll(F[:, :, 2], -1, axis=1)
    mid /= np.linalg.norm(mid, axis=2, keepdims=True)
    assert np.min(np.einsum("pnj,pnj->pn", chord, mid)) > math.cos(math.radians(1.0))
    assert np.max(p.frame_error) < 0.01  # sections stay rectangular to 0.6 deg
    # flat ring: curvature R0 k1 = c on the sides and R0 / rc on the corners, no twist
    k0 = result.curvature_bar[0]
    sides, corners = result.nodes_of_kind(SegmentKind.SIDE), result.nodes_of_kind(SegmentKind.CORNER)
    assert np.allclose(k0[sides, 0], -1.8, atol=0.02)
    assert np.allclose(k0[corners, 0], ring.R0 / ring.corner_radius, rtol=0.02)
    assert np.max(np.abs(k0[:, 1:])) < 1e-6
    # the half model imposes only the mirror E2 -> -E2; the mirror E3 -> -E3 of the symmetric
    # path (SPEC 3) emerges: p(s) and the mirror image of p(L/2 - s) coincide to 0.1 % of R0
    s = result.node_s
    partner = np.array([np.argmin(np.abs(s - (0.5 * L - sj) % L)) for sj in s])
    assert np.allclose(s[partner], (0.5 * L - s) % L, atol=1e-9 * L)  # the node set is symmetric
    mirrored = result.points[:, partner] * [1.0, 1.0, -1.0]
    assert np.max(np.abs(mirrored - result.points)) < 1e-3 * ring.R0


@pytest.mark.slow
def test_fe_result_feeds_analysis_io_and_plots(concave, tmp_path):
    from ringfold.io import write_curves_csv
    from ringfold.plotting import save_figures

    result, fe, _ = concave
    assert math.isfinite(fe.peak_moment) and math.isfinite(fe.packing_ratio)
    paths = save_figures(result, tmp_path)
    assert all(path.stat().st_size > 0 for path in paths.values())
    lines = write_curves_csv(result, tmp_path / "curves.csv").read_text().splitlines()
    assert len(lines) == len(result.path) + 1


@pytest.mark.slow
def test_compare_command_straight_hexagon(tmp_path):
    """`ringfold compare` runs rod (and the full-ring model where it exists) and FE, prints the
    table and writes it with the figure; the straight hexagon's agreement is checked on it."""
    res = CliRunner().invoke(main, ["compare", "--polygon", "6", "--curvature", "0", *COARSE_CLI,
                                    "--out", str(tmp_path), "--quiet"], catch_exceptions=False)
    assert res.exit_code == 0, res.output
    assert "peak moment" in res.output and "packing ratio" in res.output and "fe - rod" in res.output
    assert (tmp_path / "comparison.png").stat().st_size > 0
    table = json.loads((tmp_path / "comparison.json").read_text())
    rows = table["rows"]
    assert "fe" in table["models"] and table["reference"] == "rod"
    # issue #6 acceptance for the straight hexagon (same tolerances as the concave one)
    assert abs(rows["packing ratio"]["difference"]["fe"]) < 0.5           # in percentage points
    assert abs(rows["peak moment"]["relative"]["fe"]) < 0.05
    assert abs(rows["theta at peak"]["difference"]["fe"]) < 0.05
    assert rows["loops"]["values"]["fe"] == rows["loops"]["values"]["rod"] == 3
    assert rows["classification"]["values"]["fe"] == rows["classification"]["values"]["rod"] == "foldable"
    # the source study reports 10.6 % for this ring from 3D finite elements
    assert rows["packing ratio"]["values"]["fe"] == pytest.approx(10.6, abs=0.5)


def test_fe_export_command_writes_a_calibrated_deck(tmp_path):
    out = tmp_path / "ring.inp"
    res = CliRunner().invoke(main, ["fe", "export", "--polygon", "6", "-c", "-1.8", "--element-size", "5",
                                    "--out", str(out)], catch_exceptions=False)
    assert res.exit_code == 0, res.output
    text = out.read_text()
    assert "*ELEMENT, TYPE=B32R" in text and "*DYNAMIC" in text
    nu = float(text.split("*ELASTIC\n")[1].split("\n")[0].split(",")[1])
    assert 0.3 < nu < 0.5  # the torsion-calibrated ratio, not the true 0.3


@pytest.mark.slow
@pytest.mark.parametrize("part", [ModelPart.FULL, ModelPart.QUARTER])
def test_other_model_parts_against_the_half(concave, part):
    """Short folds (to theta = 0.2 in four increments, about 10 s each) of the full ring (no
    symmetry imposed: A fixed, B free) and of the quarter (both mirror planes, a rigid knot
    at S) against the half model's energy curve."""
    from scipy.interpolate import CubicHermiteSpline

    from ringfold.results import Loading

    result, _, _ = concave
    options = FEOptions(element_size=20e-3, increments=4, initial_increments=4, part=part)
    other = solve(result.ring, loading=Loading(theta_end=0.2), options=options)
    assert other.status is FoldStatus.COMPLETED, other.message
    check_path_invariants(other)
    assert other.model_data["mesh"].element_count == result.model_data["mesh"].element_count * part.fraction / 0.5
    half = CubicHermiteSpline(result.path.theta, result.path.energy_bar, result.path.denergy_ds)
    ratio = other.path.energy_bar[1:] / half(other.path.theta[1:])
    if part is ModelPart.FULL:
        # same mesh, same equilibria (the symmetric one is the one reached): measured 3e-6; 1e-3
        # leaves room for the interpolation of the half model's path between its increments
        assert np.allclose(ratio, 1.0, atol=1e-3)
    else:
        # the knot at S makes that section rigid, a constraint the half does not have: under
        # prescribed rotations a constraint can only raise the strain energy (minimum potential
        # energy), and here by little (measured +0.06 %)
        assert np.all(ratio > 1.0) and np.all(ratio < 1.002)
    # the reconstructed whole ring starts flat and on the deployed ring
    assert np.allclose(other.points[0], result.ring.positions(other.node_s), atol=1e-9)
