"""Classification rules of ringfold.analysis.summarize that no reference case reaches today."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import ringfold.analysis as analysis
from ringfold import CircleRing, PolygonRing, fold, summarize
from ringfold.analysis import FoldState
from ringfold.continuation import ContinuationSettings


@pytest.mark.parametrize("loops, packing", [(0, 0.4), (3, 1.44)])
def test_an_end_with_no_loop_or_more_area_than_deployed_is_never_foldable(monkeypatch, loops, packing):
    result = fold(PolygonRing(6, -1.8))
    assert summarize(result).state is FoldState.FOLDABLE
    real = analysis.folded_shape

    def altered(*args, **kwargs):
        return replace(real(*args, **kwargs), loops=loops, packing_ratio=packing)

    monkeypatch.setattr(analysis, "folded_shape", altered)
    s = summarize(result)
    assert s.state is FoldState.UNKNOWN and s.bistable is True
    assert f"{loops} loops" in s.extra["state_reason"] and "no compact multi-loop state" in s.extra["state_reason"]


@pytest.mark.parametrize("max_step", [None, 0.1, 0.02])
def test_the_circles_symmetric_fold_passes_through_itself_at_every_step_the_inversion_never(max_step):
    """Without thickness the circle's symmetric fold makes strands cut through each other (measured near theta = 2.5-2.6 on the default
    path and on ones with 5 and 25 times smaller steps); the convex hexagon that turns
    inside out never does. Both keep their classification, with the passages reported."""
    kw = {} if max_step is None else {"continuation": ContinuationSettings(max_step=max_step, max_lam_step=max_step)}
    circle = summarize(fold(CircleRing(), **kw))
    assert circle.state is FoldState.FOLDABLE and circle.extra["passes_through_itself"] is True
    for p in circle.extra["passages"]:
        a, b = p["s_over_length"]
        assert 2.4 < p["theta"] < 2.9 and 0.0 <= a < b < 1.0
    inverts = summarize(fold(PolygonRing(6, 3.0), **kw))
    assert inverts.state is FoldState.INVERTS
    assert inverts.extra["passes_through_itself"] is False and inverts.extra["passages"] == []


def test_an_equilibrium_on_a_stretch_that_runs_back_in_theta_is_read_along_the_path():
    """A path with two folds in theta: theta(s) = s - 3 s^2 / 4 + s^3 / 6 runs back on
    1 < s < 2. M(s) = s - 3/2 vanishes at s = 3/2 (theta = 3/8), rising along the path but
    falling with theta there: an unstable state, whose energy is U(3/2) of the path
    (dU/ds = 4 M dtheta/ds), not the energy where the first stretch passes theta = 3/8."""
    from ringfold.results import FoldPath

    s = np.linspace(0.0, 3.0, 61)
    theta = s - 0.75 * s**2 + s**3 / 6
    dtheta = 1.0 - 1.5 * s + 0.5 * s**2
    M, dM = s - 1.5, np.ones_like(s)

    def energy(x):  # integral of 4 (x - 3/2)(1 - 3x/2 + x^2/2) dx from 0
        return 4.0 * (x**4 / 8 - 0.75 * x**3 + 1.625 * x**2 - 1.5 * x)

    U, dU = energy(s), 4.0 * M * dtheta
    real = fold(PolygonRing(6, -1.8))
    n = len(s)
    path = FoldPath(theta=theta, moment_bar=M, energy_bar=U, dtheta_ds=dtheta, dmoment_ds=dM, denergy_ds=dU,
                    arclength=s, stability_parity=np.ones(n), residual_norm=np.zeros(n), frame_error=np.zeros(n),
                    iterations=np.zeros(n, dtype=int))
    crossings = [e for e in analysis.unloaded_equilibria(replace(real, path=path))[1:]]
    assert len(crossings) == 1
    (e,) = crossings
    assert abs(e.theta - 0.375) < 1e-9 and not e.stable
    assert abs(e.energy_bar - energy(1.5)) < 1e-6


def test_the_saddle_energy_of_the_default_path_matches_a_refined_path():
    """The saddle's energy is the path's Hermite interpolant at the zero of M: on the
    default 66-point path of the concave hexagon it agrees with a path of 30 times smaller
    steps to 1e-5 relative (measured 8e-7; a straight line between path points was 3e-4
    off)."""
    coarse = summarize(fold(PolygonRing(6, -1.8))).saddle_energy
    fine = summarize(fold(PolygonRing(6, -1.8),
                          continuation=ContinuationSettings(max_step=0.015, max_lam_step=0.015))).saddle_energy
    assert abs(coarse - fine) < 1e-5 * fine


def test_a_summary_without_the_passage_search_says_why_it_has_none():
    result = fold(CircleRing())
    off = summarize(result, passages=False)
    assert off.extra["passes_through_itself"] is None and off.extra["passages"] is None
    assert "not looked for" in off.null_reasons["passes_through_itself"]
    on = summarize(result)
    assert on.extra["passes_through_itself"] is True
    # everything else is the same summary
    assert off.to_dict()["packing_ratio"] == on.to_dict()["packing_ratio"] and off.state is on.state
