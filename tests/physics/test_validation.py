"""The validation table: every covered case of the source study against the references, with tolerances."""

import math
import re

import pytest

from ringfold.studies.validation import TOLERANCES, ValidationRow, format_table, validation_rows, validation_summary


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
    assert "c = -2.094395" in notes["6-gon c=-2.1"] and "c = 3.613" in notes["8-gon c=3.63"]
    # the printed value that was run is itself admissible (it can be typed back)
    import re

    from ringfold.geometry import admissible_curvature_range
    for case, sides in (("6-gon c=-2.1", 6), ("8-gon c=3.63", 8)):
        printed = float(re.search(r"ran the limit, c = (-?[0-9.]+)", notes[case]).group(1))
        low, high = admissible_curvature_range(sides)
        assert low <= printed <= high and min(printed - low, high - printed) < 1e-6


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
    lines = text.splitlines()
    assert lines[0].split()[:4] == ["case", "quantity", "ringfold", "reference"]
    assert "tolerance" in lines[0] and "check" in lines[0]
    assert max(len(line) for line in lines) <= 100
    # every row is printed once, with its verdict, and the notes it points to are printed below
    body = lines[2:2 + len(rows)]
    assert all(re.search(r"\s(pass|FAIL|info)\s", line + " ") for line in body)
    assert [line.split()[0] for line in body] == [r.case.split()[0] for r in rows]
    for k in range(1, 1 + max(int(m) for m in re.findall(r"\[(\d+)\]", text))):
        assert any(line.startswith(f"[{k}] ") for line in lines), k
    row = ValidationRow("x", "q", 1.5, 2.0, "exact")
    assert row.difference == -0.5 and row.relative_difference == -0.25
    assert math.isnan(ValidationRow("x", "q", "a", "-", "-").relative_difference)


def test_every_checked_row_passes_and_the_fe_packing_is_explained(rows):
    assert validation_summary(rows)["ok"], [r for r in rows if r.check == "fail"]
    for r in rows:
        if r.source.startswith("source study") and r.quantity == "packing_ratio":
            assert r.check == "info" and r.explanation  # shown with the reason it differs
        elif r.source in ("exact", "source study (3D FE)"):
            assert r.check == "pass" and r.tolerance.reason


def test_a_value_outside_its_tolerance_fails():
    # just outside and just inside the stated relative tolerance of the folded energy
    tol = TOLERANCES[("exact", "energy_at_pi")].value
    assert ValidationRow("x", "energy_at_pi", 10.0 * (1 + 2 * tol), 10.0, "exact").check == "fail"
    assert ValidationRow("x", "energy_at_pi", 10.0 * (1 + 0.5 * tol), 10.0, "exact").check == "pass"
    assert ValidationRow("x", "loops", 1, 3, "source study (3D FE)").check == "fail"
    assert ValidationRow("x", "energy_at_pi", None, 10.0, "exact").check == "fail"  # a missing value is no pass
