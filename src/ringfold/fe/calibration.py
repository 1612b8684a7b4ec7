"""Torsion calibration of CalculiX's expanded beam by a twist test (issue #6).

Contract: :func:`calibrate_torsion` runs the linear twist test of
:func:`ringfold.fe.deck.twist_test_deck` through ccx, measures the torsional stiffness
``GJ_fe`` of the expanded ``B32R`` beam at a given element length, and returns the
effective Poisson ratio with which the expanded beam has the Saint-Venant stiffness
``GJ`` of SPEC 3, checked by a second twist test with that ratio.

Why a Poisson ratio. CalculiX expands each beam into one 20-node brick per section. Its
bending stiffnesses ``EI1``, ``EI2`` are those of the rectangle (measured: within the
end-constraint effect, which vanishes as ``1/L``, for any ``nu``), but one brick cannot
represent the warping of a ``4:1`` rectangle and its torsion constant ``J_fe`` is about
11 % larger than ``lambda h t^3 / 3``. For an isotropic prism ``J_fe`` is a property of
the section and the element alone (the Saint-Venant warping does not depend on the
material), so ``GJ_fe = G J_fe`` and the shear modulus ``G_eff = G J / J_fe`` gives the
right ``GJ``; with ``E`` unchanged that is ``nu_eff = E / (2 G_eff) - 1``. The check run
verifies the premise (``J_fe`` independent of ``nu``) instead of assuming it.

End effects: the twisted end is a constrained section, which changes the strip's
compliance by a constant. Two strips of ``n`` and ``2 n`` elements give
``GJ_fe = (L2 - L1) / (C2 - C1)`` with ``C = twist^2 / (2 U)``, free of it.
"""

from __future__ import annotations

import math
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from ..section import Material, Section, Stiffness
from ..units import MM
from .deck import twist_test_deck
from .run import read_dat_totals, run_ccx

__all__ = ["CalibrationError", "TorsionCalibrationResult", "calibrate_torsion", "measure_torsional_stiffness"]

#: Twist angle of the linear test (rad): small, the test is linear anyway.
TWIST = 1e-3

#: Element counts of the two strips of the test.
STRIP_ELEMENTS = (8, 16)


class CalibrationError(RuntimeError):
    """The twist test failed or gave no admissible effective Poisson ratio."""


@dataclass(frozen=True)
class TorsionCalibrationResult:
    """Outcome of :func:`calibrate_torsion` (stiffnesses in N m^2).

    Attributes
    ----------
    element_size : float
        Element length of the test strips in m.
    GJ : float
        Target: Saint-Venant ``G J`` of SPEC 3.
    GJ_fe : float
        Measured stiffness of the expanded beam with the true Poisson ratio.
    stiffness_ratio : float
        ``GJ_fe / GJ`` (about 1.11 for ``h/t = 4``).
    poisson_ratio : float
        Effective Poisson ratio to write into the deck.
    GJ_check : float
        Stiffness measured again with ``poisson_ratio`` (should equal ``GJ``).
    seconds : float
        Wall time of the two ccx runs.
    """

    element_size: float
    GJ: float
    GJ_fe: float
    stiffness_ratio: float
    poisson_ratio: float
    GJ_check: float
    seconds: float

    @property
    def check_error(self) -> float:
        """Relative error ``GJ_check / GJ - 1`` of the calibrated beam."""
        return self.GJ_check / self.GJ - 1.0


def measure_torsional_stiffness(section: Section, material: Material, element_size: float, *,
                                poisson_ratio: float | None = None, elements: tuple[int, int] = STRIP_ELEMENTS,
                                ccx: str | None = None, folder: str | Path | None = None,
                                timeout: float | None = 120.0) -> tuple[float, float]:
    """``GJ_fe`` (N m^2) of the expanded ``B32R`` beam from a twist test of two strips.

    Returns ``(GJ_fe, single)``: the end-effect-free stiffness from the two strips, and
    the naive ``2 U L / twist^2`` of the shorter strip alone (which includes the ends).
    """
    if len(elements) != 2 or elements[0] == elements[1]:
        raise ValueError(f"the twist test needs two different strip lengths, got elements = {elements!r}")
    text = twist_test_deck(section, material, element_size, tuple(elements), poisson_ratio=poisson_ratio, twist=TWIST)
    with tempfile.TemporaryDirectory(prefix="ringfold-twist-") as tmp:
        where = Path(folder) if folder is not None else Path(tmp)
        run = run_ccx(text, where, "twist", ccx=ccx, timeout=timeout)
        if not run.ok:
            raise CalibrationError(f"twist test failed: {run.message} (folder {where})")
        totals = read_dat_totals(run.path(".dat"))
    energies = []
    for k in range(1, len(elements) + 1):
        key = ("internal", f"ETWIST{k}")
        if key not in totals:
            raise CalibrationError(f"twist test: no strain energy printed for elset ETWIST{k}")
        energies.append(float(totals[key][1][-1]))  # N mm
    lengths = [n * element_size / MM for n in elements]  # mm
    compliance = [TWIST**2 / (2.0 * U) for U in energies]     # mm / (N mm^2): C = L / GJ_fe + c_end
    GJ_mm = (lengths[1] - lengths[0]) / (compliance[1] - compliance[0])  # N mm^2
    if not (math.isfinite(GJ_mm) and GJ_mm > 0):
        raise CalibrationError(f"twist test gave a non-positive torsional stiffness ({GJ_mm!r} N mm^2)")
    single = lengths[0] / compliance[0] * MM**2
    return GJ_mm * MM**2, single


def calibrate_torsion(section: Section, material: Material, element_size: float, *, ccx: str | None = None,
                      timeout: float | None = 120.0) -> TorsionCalibrationResult:
    """Effective Poisson ratio that gives the expanded beam the torsional stiffness ``GJ``.

    Parameters
    ----------
    section, material
        The strip (SI units).
    element_size
        Element length in m of the test strips (use the fold mesh's element size).
    ccx
        CalculiX executable (see :func:`ringfold.fe.run.find_ccx`).
    timeout
        Seconds allowed for each of the two ccx runs.

    Raises
    ------
    CalibrationError
        If a run fails or the effective Poisson ratio would leave ``(-1, 0.5)``.
    """
    start = time.perf_counter()
    GJ = Stiffness(section, material).GJ
    GJ_fe, _ = measure_torsional_stiffness(section, material, element_size, ccx=ccx, timeout=timeout)
    ratio = GJ_fe / GJ
    G_eff = material.shear_modulus / ratio
    nu_eff = material.youngs_modulus / (2.0 * G_eff) - 1.0
    if not (-1.0 < nu_eff < 0.5):
        raise CalibrationError(
            f"the expanded beam is {ratio:.4f} times as stiff in torsion as G J; the effective Poisson ratio "
            f"{nu_eff:.4f} that would correct it is outside (-1, 0.5): use torsion_calibration='none' or a "
            "different section")
    GJ_check, _ = measure_torsional_stiffness(section, material, element_size, poisson_ratio=nu_eff, ccx=ccx,
                                              timeout=timeout)
    return TorsionCalibrationResult(element_size=float(element_size), GJ=GJ, GJ_fe=GJ_fe, stiffness_ratio=ratio,
                                    poisson_ratio=nu_eff, GJ_check=GJ_check, seconds=time.perf_counter() - start)
