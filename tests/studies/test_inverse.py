"""Inverse design: straight-line loops and the smallest packing, against SPEC 6's force-free state."""

from __future__ import annotations

import json
import math

import pytest
from click.testing import CliRunner

from ringfold.cli import main
from ringfold.geometry import admissible_curvature_range
from ringfold.results import Model
from ringfold.studies.inverse import (CurvatureSearch, NoStraightCurvature, force_free_straight_curvature, inverse_design,
                              ring_length_bar)
from ringfold.sweep import SweepSettings

RC = 0.025  # rc / R0 of the default specimen


def _hexagon_fixed_point(rc=RC):
    """c = -4 pi / L(c) for the concave hexagon, by hand: under the 'source' convention
    concave sides keep length R0, each corner turns by pi/3 - c and has length rc |pi/3 - c|."""
    c = -2.0
    for _ in range(200):
        c = -4 * math.pi / (6 * (1.0 + rc * abs(math.pi / 3 - c)))
    return c


def test_force_free_prediction_solves_its_scalar_equation():
    c6 = force_free_straight_curvature(6)
    assert c6 == pytest.approx(_hexagon_fixed_point(), abs=1e-12)  # independent of the package geometry
    assert -1.96 < c6 < -1.94
    for sides, layers in [(6, 1), (12, 1), (4, 2), (6, 2)]:
        c = force_free_straight_curvature(sides, layers)
        assert c + 4 * math.pi / ring_length_bar(sides, c, layers) == pytest.approx(0.0, abs=1e-12)
        assert admissible_curvature_range(sides)[0] < c < 0
    # a double-layer ring is twice as long: half the curvature shift, about half the curvature
    assert force_free_straight_curvature(6, 2) == pytest.approx(0.5 * c6, rel=0.03)


def test_single_layer_square_cannot_fold_straight():
    with pytest.raises(NoStraightCurvature, match=r"1-layer 4-gon .* c \+ 4 pi R0 / L_ring = 0\.9"):
        force_free_straight_curvature(4)


@pytest.mark.parametrize("sides", [6, 12])
def test_rod_model_finds_the_force_free_straight_curvature(sides):
    search = CurvatureSearch(sides)
    assert search.model is Model.ROD
    res = search.straight_line(scan=9, start="scan")
    assert res.converged, res.message
    # the issue asks for 0.01; the rod model's folded state is force-free to its mesh error
    # (~1e-5 in k1 R0), so the roots agree far closer: 1e-3 still fails on a real mismatch
    assert res.curvature == pytest.approx(res.predicted, abs=1e-3)
    assert abs(res.side_curvature_bar) < 1e-3
    at_root = search.evaluate(res.curvature)
    assert at_root.folded and at_root.loops == 3
    assert res.bracket[0] < res.curvature < res.bracket[1] and res.band[0] <= res.curvature <= res.band[1]


def test_hexagon_inverse_design_and_the_source_study():
    res = inverse_design(6, scan=7)
    s, p, ref = res.straight, res.packing, res.reference
    assert s.curvature == pytest.approx(force_free_straight_curvature(6), abs=1e-3)
    # the source's -1.8 passes the 10 % straight-sides criterion but is 0.15 less concave
    assert ref["straight_by_criterion"] and s.band[0] < -1.8 < s.band[1]
    assert -0.2 < ref["model_minus_source"] < -0.1
    # the packing keeps falling into the concave cusp: the minimum is the admissible limit,
    # more concave than the straight-line design, and packs tighter than it and than -1.8
    low, _ = admissible_curvature_range(6)
    assert p.at_limit and p.curvature == pytest.approx(low, abs=1e-9)
    assert p.packing_ratio < s.packing_ratio < ref["packing_ratio"]
    # relation to the folded straight-sided ring: c* = -(4 pi / L(0)) L(0) / L(c*)
    assert s.curvature == pytest.approx(-res.folded_straight_ring_curvature * res.length_ratio, rel=1e-3)


def test_min_packing_of_the_12_gon():
    search = CurvatureSearch(12)
    p = search.min_packing(scan=5)
    low, _ = admissible_curvature_range(12)
    folded = [e for e in search.evaluations.values() if e.folded and math.isfinite(e.packing_ratio)]
    assert p.packing_ratio == min(e.packing_ratio for e in folded)
    assert p.at_limit and p.curvature == pytest.approx(low, abs=1e-9)


@pytest.mark.slow
def test_double_layer_square_on_the_full_ring_model():
    # coarse mesh: 60 nodes per layer, 0.3 rad per edge; its k1 R0 error (~1e-3) moves the root
    # by about as much, well inside the 0.01
    search = CurvatureSearch(4, layers=2, settings=SweepSettings(der_nodes_per_layer=60, der_max_edge_turning=0.3))
    assert search.model is Model.DER
    res = search.straight_line(start="prediction", xtol=1e-3)
    assert res.converged, res.message
    assert res.curvature == pytest.approx(res.predicted, abs=0.01)
    assert search.evaluate(res.curvature).loops == 4  # the double-layer ring folds into four loops
    assert res.folds <= 6


def test_rod_model_is_refused_for_double_layer_rings():
    with pytest.raises(ValueError, match="use model 'der'"):
        CurvatureSearch(4, layers=2, model="rod")


def test_cli_inverse_json():
    res = CliRunner().invoke(main, ["inverse", "--polygon", "6", "--scan", "5", "--no-packing", "--json"],
                             catch_exceptions=False)
    assert res.exit_code == 0, res.output
    data = json.loads(res.output)
    assert data["straight"]["curvature"] == pytest.approx(data["straight"]["predicted"], abs=1e-3)
    assert data["packing"] is None and data["model"] == "rod"
    bad = CliRunner().invoke(main, ["inverse", "--polygon", "4", "--scan", "5", "--no-packing"])
    assert bad.exit_code == 0 and "straight-line loops   c = nan" in bad.output
