"""``fold()`` as one verb over the model registry: typed options, applicability, statuses, provenance."""

from __future__ import annotations

import dataclasses
import math

import pytest

from ringfold import (MODELS, CircleRing, CoiledPolygonRing, ContinuationSettings, DEROptions, FEOptions, FoldStatus,
                      Model, ModelNotApplicable, PolygonRing, RodOptions, __version__, applicable_models,
                      check_applicable, fold, summarize)
from ringfold.continuation import Status


def test_every_model_is_registered_with_its_options_type():
    assert set(MODELS) == set(Model)
    assert {m: e.options_type for m, e in MODELS.items()} == {Model.ROD: RodOptions, Model.DER: DEROptions,
                                                               Model.FE: FEOptions}
    # the solvers resolve (imported only now)
    for entry in MODELS.values():
        assert callable(entry.solve_function())


def test_options_of_another_model_are_an_error_naming_both():
    with pytest.raises(TypeError, match="RodOptions, got DEROptions"):
        fold(PolygonRing(6, 0.0), model=Model.ROD, options=DEROptions())
    with pytest.raises(TypeError, match="belong to no model"):
        fold(PolygonRing(6, 0.0), options=ContinuationSettings())


def test_continuation_settings_are_refused_by_the_finite_element_model():
    # ccx follows the path itself: silently ignoring the settings would mislead
    with pytest.raises(TypeError, match="does not take ContinuationSettings"):
        fold(PolygonRing(6, 0.0), model=Model.FE, continuation=ContinuationSettings())


def test_the_model_follows_from_the_options_when_not_given():
    result = fold(PolygonRing(6, 0.0), options=DEROptions(nodes=60, stability=False))
    assert result.model is Model.DER and result.options == DEROptions(nodes=60, stability=False)


def test_applicability_is_one_rule_with_one_message():
    odd, coiled = PolygonRing(5, 0.0), CoiledPolygonRing(4, 2, 0.0)
    assert applicable_models(PolygonRing(6, 0.0)) == (Model.ROD, Model.DER)
    assert applicable_models(CircleRing()) == (Model.ROD, Model.DER)
    assert applicable_models(odd) == applicable_models(coiled) == (Model.DER,)
    with pytest.raises(ModelNotApplicable, match="even number of sides") as info:
        fold(odd)
    assert info.value.model is Model.ROD and info.value.ring == odd
    assert info.value.advice("use --model der").endswith("; use --model der")
    # the FE model's default half ring needs the mirrors too; its full ring does not
    with pytest.raises(ModelNotApplicable, match="half-ring FE model"):
        check_applicable(odd, Model.FE)
    check_applicable(odd, Model.FE, FEOptions(part="full"))


def test_every_continuation_stop_reason_survives_into_the_fold_status():
    for status in Status:
        fs = FoldStatus.from_continuation(status)
        assert fs.value == status.value and fs.ok is status.ok
        assert fs.outcome == ("completed" if status.ok else "failed")
        assert len(fs.explanation) > 20
    assert FoldStatus.TIMED_OUT.outcome == FoldStatus.SOLVER_STOPPED.outcome == "failed"


def test_a_stopped_fold_keeps_its_reason_and_the_converged_path():
    result = fold(PolygonRing(6, 0.0), continuation=ContinuationSettings(max_steps=3))
    assert result.status is FoldStatus.MAX_STEPS
    assert len(result.path) == 4 and 0 < result.path.theta[-1] < math.pi
    assert f"path kept up to theta = {result.path.theta.max():.4f} rad" in result.message
    s = summarize(result)
    assert s.status == "failed" and s.stop_reason == "max_steps"


def test_results_carry_their_options_and_version():
    options = RodOptions(max_step_length=0.04)
    result = fold(PolygonRing(6, 0.0), options=options, continuation=ContinuationSettings(max_lam_step=0.1))
    assert result.options is options and result.continuation == ContinuationSettings(max_lam_step=0.1)
    assert result.version == __version__
    # a result of another version keeps its own provenance
    assert dataclasses.replace(result, version="0.0.1").version == "0.0.1"
