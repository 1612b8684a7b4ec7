import math

import pytest

from ringfold import Material, Section, Stiffness
from ringfold.section import torsion_factor


def test_spec_values_for_default_specimen():
    # SPEC 6: lambda = 0.8424, alpha = 0.7716, beta = 12.345 for h/t = 4, nu = 0.3 (4 digits given)
    st = Stiffness(Section(0.5e-3, 2e-3), Material(200e9, 0.3))
    assert st.section.torsion_factor == pytest.approx(0.8424, abs=5e-5)
    assert st.alpha == pytest.approx(0.7716, abs=5e-5)
    assert st.beta == pytest.approx(12.345, abs=5e-4)


def test_ratios_match_closed_forms():
    sec, mat = Section(0.3e-3, 3e-3), Material(70e9, 0.33)
    st = Stiffness(sec, mat)
    lam = sec.torsion_factor
    assert st.alpha == pytest.approx((1 + mat.poisson_ratio) / (2 * lam), rel=1e-14)
    assert st.beta == pytest.approx(st.alpha * (sec.height / sec.thickness) ** 2, rel=1e-14)
    assert mat.shear_modulus == pytest.approx(mat.youngs_modulus / (2 * (1 + mat.poisson_ratio)), rel=1e-15)
    assert st.GJ == pytest.approx(mat.shear_modulus * lam * sec.height * sec.thickness**3 / 3, rel=1e-14)


def test_torsion_factor_limits():
    # thin-strip limit: lambda -> 1 - 0.630 d/w (192 zeta(5)(1 - 1/32) / pi^5 = 0.6302)
    assert torsion_factor(1000.0) == pytest.approx(1 - 0.63025 / 1000.0, abs=1e-6)
    # square: J = 0.1406 a^4, i.e. lambda = 3 * 0.14058 = 0.4217 (Timoshenko & Goodier)
    assert torsion_factor(1.0) == pytest.approx(0.42173, abs=1e-4)


def test_torsion_uses_long_over_short_side():
    a, b = Section(0.5e-3, 2e-3), Section(2e-3, 0.5e-3)
    assert a.J == pytest.approx(b.J, rel=1e-14)


@pytest.mark.parametrize("kwargs, word", [
    ({"thickness": 0.0}, "thickness"), ({"height": -1e-3}, "height"), ({"thickness": math.nan}, "thickness"),
])
def test_bad_sections(kwargs, word):
    with pytest.raises(ValueError, match=word):
        Section(**kwargs)


@pytest.mark.parametrize("kwargs, word", [
    ({"youngs_modulus": -1.0}, "youngs_modulus"), ({"poisson_ratio": 0.5}, r"\(-1, 0.5\)"),
    ({"poisson_ratio": -1.0}, "poisson_ratio"),
])
def test_bad_materials(kwargs, word):
    with pytest.raises(ValueError, match=word):
        Material(**kwargs)


def test_specs_are_immutable():
    with pytest.raises(AttributeError):
        Section().thickness = 1.0
