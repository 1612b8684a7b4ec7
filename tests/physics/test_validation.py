"""The validation table: every covered SPEC 6 case against the exact references."""

import math

import pytest

from ringfold.studies.validation import ValidationRow, format_table, validation_rows


@pytest.fixture(scope="module")
def rows():
    return validation_rows()


def test_every_case_is_in_the_table(rows):
    cases = {r.case for r in rows}
    assert "circle" in cases
    assert {"6-gon c=-2.1", "6-gon c=-1.8", "6-gon c=-1", "6-gon c=0", "6-gon c=2", "6-gon c=3"} <= cases
    assert {"8-gon c=-2.87", "8-gon c=-1.94", "8-gon c=0", "8-gon c=2", "8-gon c=3.63"} <= cases
    # the two listed extremes beyond this package's range are clamped, and say so
    notes = {r.case: r.note for r in rows if r.note}
    assert "ran c = -2.0944" in notes["6-gon c=-2.1"] and "ran c = 3.6131" in notes["8-gon c=3.63"]


def test_exact_references_agree(rows):
    for r in rows:
        if r.source != "exact":
            continue
        if r.quantity == "moment_at_pi":
            assert abs(r.computed) < 1e-8, r
        elif r.quantity == "loops":
            assert r.computed == r.reference
        elif r.quantity == "packing_ratio":
            # outline noding/Hermite error ~1e-4 relative; SPEC 6 asks for 1e-3
            assert r.relative_difference == pytest.approx(0.0, abs=1e-3), r
        else:
            # RK4 discretization error at the default mesh is below 3e-5 (see convergence test)
            assert r.relative_difference == pytest.approx(0.0, abs=1e-4), r


def test_reported_fe_values_are_compared_not_matched(rows):
    fe = {(r.case, r.quantity): r for r in rows if r.source.startswith("source study")}
    straight = fe[("6-gon c=0", "packing_ratio")]
    assert abs(straight.difference) < 0.005  # the 0.5 points
    assert fe[("6-gon c=-1.8", "loops")].difference == 0
    assert fe[("6-gon c=-1.8", "straight_sides")].difference == "same"


def test_table_formatting(rows):
    text = format_table(rows)
    assert text.splitlines()[0].split()[:4] == ["case", "quantity", "computed", "reference"]
    assert len(text.splitlines()) == len(rows) + 2
    row = ValidationRow("x", "q", 1.5, 2.0, "exact")
    assert row.difference == -0.5 and row.relative_difference == -0.25
    assert math.isnan(ValidationRow("x", "q", "a", "-", "-").relative_difference)
