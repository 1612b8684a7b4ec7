"""Classification rules of ringfold.analysis.summarize that no reference case reaches today."""

from __future__ import annotations

from dataclasses import replace

import pytest

import ringfold.analysis as analysis
from ringfold import PolygonRing, fold, summarize
from ringfold.analysis import FoldState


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
