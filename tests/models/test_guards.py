"""The Python API's guards where the ring meets the section: slenderness (an error) and units (a warning)."""

from __future__ import annotations

import warnings

import pytest

from ringfold import CircleRing, Material, PolygonRing, Section, fold, summarize
from ringfold.specs import LIKELY_SIZES, SLENDERNESS, OutsideValidity, SuspiciousUnits, check_units, check_validity


def test_a_ring_in_millimetres_given_as_metres_warns_and_still_folds():
    # R0 = 200 "m": the millimetre value of the source study's specimen typed into the SI API
    with pytest.warns(SuspiciousUnits, match=r"R0 = 0\.2\?"):
        result = fold(PolygonRing(6, -1.8, R0=200.0, corner_radius=5.0), Section(), Material())
    s = summarize(result)
    # the models are scale-free: the normalized answers are those of the 0.2 m ring
    reference = summarize(fold(PolygonRing(6, -1.8), Section(), Material()))
    assert s.peak_moment == pytest.approx(reference.peak_moment, rel=1e-6)


def test_a_section_in_millimetres_is_refused_with_the_rule_and_a_units_hint():
    with pytest.raises(OutsideValidity) as info:
        fold(PolygonRing(6, -1.8), Section(thickness=0.5, height=2.0), Material())
    message = str(info.value)
    assert "not slender" in message and f"at most {SLENDERNESS:g} x" in message  # what is wrong, what is allowed
    assert "metres" in message  # and the likely cause


def test_the_source_study_sizes_pass_silently():
    # the default specimen (R0 = 200 mm, t = 0.5 mm, h = 2 mm, rc = 5 mm, E = 200 GPa) and the
    # largest ring of the hostile cases that is still slender: no error, no warning
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for ring in (PolygonRing(6, -1.8), PolygonRing(8, 3.6), CircleRing(), PolygonRing(6, 0.0, R0=1.0)):
            check_validity(ring, Section())
            check_units(ring, Section(), Material())


@pytest.mark.parametrize("ring, section, material, what", [
    (CircleRing(R0=LIKELY_SIZES["ring_radius_m"] * 1.5), Section(), Material(), "equivalent radius"),
    (CircleRing(), Section(0.2, 0.4), Material(), "section"),
    (CircleRing(), Section(), Material(200.0, 0.3), "Pa"),
])
def test_each_unlikely_size_warns(ring, section, material, what):
    with pytest.warns(SuspiciousUnits, match=what):
        check_units(ring, section, material)
