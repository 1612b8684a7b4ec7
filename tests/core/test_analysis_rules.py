"""Classification rules of ringfold.analysis.summarize that no reference case reaches today."""

from __future__ import annotations

from dataclasses import replace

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
