"""Cross-section, material and the stiffness of a rectangular strip (SPEC section 3).

Contract: validated, immutable descriptions of the strip's rectangular section
(thickness ``t`` in the ring's plane, height ``h`` out of it) and of its isotropic
material, and the derived rod stiffnesses ``EI1``, ``EI2``, ``GJ`` and their ratios
``alpha = EI1/GJ`` and ``beta = EI2/GJ`` used by the normalized rod equations.

Units are SI throughout the Python API (metres, pascals, newtons); the command line
converts from millimetres and gigapascals. This module knows nothing about rings.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from functools import cached_property

from .limits import MODULUS_RANGE, as_number, check_in_range, check_length

__all__ = ["Material", "Section", "Stiffness", "torsion_factor"]




@functools.lru_cache(maxsize=1024)
def torsion_factor(aspect: float, rtol: float = 1e-15) -> float:
    """Saint-Venant torsion factor ``lambda`` of a rectangle (SPEC section 3).

    ``J = lambda * w * d**3 / 3`` for a rectangle of width ``w`` and depth ``d <= w``, with

        lambda = 1 - (192 / pi^5) (d / w) sum_{k>=1} tanh((2k-1) pi w / (2 d)) / (2k-1)^5

    The series is summed until the next term is below ``rtol`` times the partial sum
    (some hundred terms; the values are cached, every fold of a section asks again).

    Parameters
    ----------
    aspect
        ``w / d >= 1``, the long side over the short side (``h / t`` for the ring strip).
    rtol
        Relative truncation tolerance of the series.

    Returns
    -------
    float
        ``lambda`` in (0, 1); 0.8424 for ``aspect = 4``.
    """
    aspect = check_in_range("aspect ratio", aspect, 1.0, math.inf)
    total = 0.0
    k = 1
    while True:
        odd = 2 * k - 1
        term = math.tanh(odd * math.pi * aspect / 2.0) / odd**5
        total += term
        if term < rtol * total:
            break
        k += 1
    return 1.0 - (192.0 / math.pi**5) / aspect * total


@dataclass(frozen=True)
class Material:
    """Linear-elastic material: isotropic, or with its own shear modulus.

    Parameters
    ----------
    youngs_modulus
        ``E`` in Pa (default 200 GPa, the source study's steel).
    poisson_ratio
        ``nu``, dimensionless, in (-1, 0.5).
    shear_modulus_override
        ``G`` in Pa for a strip whose shear modulus is not ``E / (2 (1 + nu))`` (a
        transversely isotropic strip: fibre composites, laminated steel). ``None`` (the
        default) is the isotropic material. It is the only way to reach torsional
        stiffness ratios ``alpha = EI1 / GJ`` beyond those of isotropic materials.
    """

    youngs_modulus: float = 200e9
    poisson_ratio: float = 0.3
    shear_modulus_override: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "youngs_modulus",
                           check_in_range("youngs_modulus (E)", self.youngs_modulus, *MODULUS_RANGE, "Pa"))
        nu = as_number("poisson_ratio (nu)", self.poisson_ratio)
        if not (-1.0 < nu < 0.5):
            raise ValueError(f"poisson_ratio (nu) {nu!r} is outside the allowed range (-1, 0.5)")
        object.__setattr__(self, "poisson_ratio", nu)
        if self.shear_modulus_override is not None:
            object.__setattr__(self, "shear_modulus_override",
                               check_in_range("shear_modulus (G)", self.shear_modulus_override, *MODULUS_RANGE, "Pa"))

    @property
    def shear_modulus(self) -> float:
        """``G`` in Pa: ``E / (2 (1 + nu))``, or the override."""
        if self.shear_modulus_override is not None:
            return self.shear_modulus_override
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))


@dataclass(frozen=True)
class Section:
    """Rectangular cross-section of the strip.

    Parameters
    ----------
    thickness
        ``t`` in m, along the material axis ``e2`` (in the deployed ring's plane, radial).
        Default 0.5 mm.
    height
        ``h`` in m, along ``e1`` (out of the deployed ring's plane). Default 2 mm.
    """

    thickness: float = 0.5e-3
    height: float = 2e-3

    def __post_init__(self) -> None:
        object.__setattr__(self, "thickness", check_length("thickness (t)", self.thickness))
        object.__setattr__(self, "height", check_length("height (h)", self.height))

    @property
    def aspect_ratio(self) -> float:
        """``h / t``."""
        return self.height / self.thickness

    @property
    def I1(self) -> float:
        """Second moment about ``e1`` (in-plane bending), ``h t^3 / 12`` in m^4."""
        return self.height * self.thickness**3 / 12.0

    @property
    def I2(self) -> float:
        """Second moment about ``e2`` (out-of-plane bending), ``t h^3 / 12`` in m^4."""
        return self.thickness * self.height**3 / 12.0

    @property
    def torsion_factor(self) -> float:
        """``lambda`` of SPEC section 3 (computed with the long side over the short side)."""
        long_side, short_side = max(self.height, self.thickness), min(self.height, self.thickness)
        return torsion_factor(long_side / short_side)

    @property
    def J(self) -> float:
        """Torsion constant ``lambda w d^3 / 3`` in m^4 (``w``, ``d`` the long and short sides)."""
        long_side, short_side = max(self.height, self.thickness), min(self.height, self.thickness)
        return self.torsion_factor * long_side * short_side**3 / 3.0


@dataclass(frozen=True)
class Stiffness:
    """Rod stiffnesses of a section made of a material.

    All in N m^2; ``alpha`` and ``beta`` are the dimensionless ratios that enter the
    normalized equations (``M_bar = M R0 / GJ``).
    """

    section: Section
    material: Material

    @cached_property
    def EI1(self) -> float:
        """In-plane bending stiffness ``E I1`` (about ``e1``) in N m^2."""
        return self.material.youngs_modulus * self.section.I1

    @cached_property
    def EI2(self) -> float:
        """Out-of-plane bending stiffness ``E I2`` (about ``e2``) in N m^2."""
        return self.material.youngs_modulus * self.section.I2

    @cached_property
    def GJ(self) -> float:
        """Torsional stiffness ``G J`` in N m^2."""
        return self.material.shear_modulus * self.section.J

    @property
    def alpha(self) -> float:
        """``EI1 / GJ``; equals ``(1 + nu) / (2 lambda)`` when ``t <= h``."""
        return self.EI1 / self.GJ

    @property
    def beta(self) -> float:
        """``EI2 / GJ``; equals ``alpha (h/t)^2``."""
        return self.EI2 / self.GJ
