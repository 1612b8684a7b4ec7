"""Every reported quantity comes from a path that supports it, or is null with a reason.

And a fold that reaches the force-free folded state with the wrong energy is a failure,
not a result; inputs outside the models' validity never reach a solver.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import ringfold.rod.solve
from ringfold import (ContinuationSettings, FoldStatus, PolygonRing, Section, fold, summarize)
from ringfold.analysis import force_free_folded_energy
from ringfold.fold import ProblemTooLarge
from ringfold.io import summary_to_json
from ringfold.specs import OutsideValidity

from .tally import tally

FOLDED_STATE = ("loops", "packing_ratio", "straight_sides", "self_intersecting", "energy_at_pi", "bistable")


def _truncated(result, points: int, status: FoldStatus):
    """The first ``points`` path points of ``result``, as a model that stopped there would return."""
    p = result.path
    path = dataclasses.replace(p, **{f.name: getattr(p, f.name)[:points] for f in dataclasses.fields(p)
                                     if getattr(p, f.name) is not None})
    return dataclasses.replace(result, path=path, status=status, message="stopped (test)", special_points=[],
                               points=result.points[:points], frames=result.frames[:points],
                               curvature_bar=result.curvature_bar[:points])


@pytest.fixture(scope="module")
def straight():
    return fold(PolygonRing(6, 0.0))


def test_a_failed_path_reports_no_peak_and_no_folded_state(straight):
    # stopped after the peak but before pi: the peak is real, the folded state is not
    i = int(np.searchsorted(straight.path.theta, 2.2))
    s = summarize(_truncated(straight, i, FoldStatus.STEP_TOO_SMALL))
    tally("api", "result")
    assert s.status == "failed" and s.stop_reason == "step_too_small" and s.state.value == "unknown"
    assert s.peak_moment == pytest.approx(summarize(straight).peak_moment, rel=1e-12)
    for name in FOLDED_STATE:
        assert getattr(s, name) is None and "did not reach the folded state" in s.null_reasons[name], name
    # stopped before the peak: no snapping point either (the last point is not a maximum)
    s = summarize(_truncated(straight, int(np.searchsorted(straight.path.theta, 1.0)), FoldStatus.MAX_STEPS))
    assert s.peak_moment is None and s.theta_at_peak is None and "no interior maximum" in s.null_reasons["peak_moment"]


def test_a_finite_element_run_stopped_after_one_point_reports_nothing_it_does_not_have(straight):
    s = summarize(_truncated(straight, 1, FoldStatus.SOLVER_STOPPED))
    tally("api", "result")
    assert s.peak_moment is None and s.packing_ratio is None and s.loops is None and s.bistable is None
    assert s.saddle_energy is None and s.barrier_to_unfold is None and s.path_points == 1
    # JSON: null, with the reasons alongside
    import json

    doc = json.loads(summary_to_json(s))
    assert doc["peak_moment"] is None and doc["packing_ratio"] is None and doc["null_reasons"]["packing_ratio"]


def test_a_moment_that_never_peaks_has_no_snapping_point(straight):
    # up to theta = 1.2 the moment only rises: the largest value is the last, not a peak
    s = summarize(fold(PolygonRing(6, 0.0), loading=dataclasses.replace(straight.loading, theta_end=1.2)))
    assert s.status == "completed" and s.peak_moment is None
    assert s.packing_ratio is None and "before the folded state" in s.null_reasons["packing_ratio"]


def test_a_fold_that_misses_its_closed_form_is_a_failure(monkeypatch):
    real = ringfold.rod.solve.solve

    def wrong_energy(*args, **kwargs):
        result = real(*args, **kwargs)
        return dataclasses.replace(result, path=dataclasses.replace(result.path,
                                                                    energy_bar=0.25 * result.path.energy_bar))

    monkeypatch.setattr(ringfold.rod.solve, "solve", wrong_energy)
    result = fold(PolygonRing(6, 0.0))
    tally("api", "clear error")
    assert result.status is FoldStatus.CHECK_FAILED and not result.status.ok
    exact = force_free_folded_energy(result)
    assert f"{exact:.6g}" in result.message and "75 %" in result.message
    assert summarize(result).packing_ratio is None  # a failure reports no folded state


def test_the_guard_passes_every_honest_fold():
    for ring in (PolygonRing(6, -1.8), PolygonRing(6, 3.0), PolygonRing(8, -2.87)):
        assert fold(ring).status is FoldStatus.COMPLETED


@pytest.mark.parametrize("ring, section, error, words", [
    (PolygonRing(6, 0.0, corner_radius=1e-4), Section(), OutsideValidity, "rc >= t"),
    (PolygonRing(6, 0.0), Section(40e-3, 40e-3), OutsideValidity, "slender"),
    (PolygonRing(6, 0.0), Section(1e-5, 2e-3), OutsideValidity, "plate"),
    (PolygonRing(1000, 0.0, R0=40.0, corner_radius=5e-3), Section(), ProblemTooLarge, "would take about"),
])
def test_the_api_refuses_what_the_models_cannot_do(ring, section, error, words):
    with pytest.raises(error, match=words):
        fold(ring, section)
    tally("api", "clear error")


def test_a_continuation_budget_is_a_stop_reason_not_a_result():
    result = fold(PolygonRing(6, 0.0), continuation=ContinuationSettings(max_steps=2))
    s = summarize(result)
    assert result.status is FoldStatus.MAX_STEPS and s.status == "failed"
    assert all(getattr(s, n) is None for n in FOLDED_STATE) and math.isfinite(s.theta_end)
