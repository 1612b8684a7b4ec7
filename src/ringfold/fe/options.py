"""Options of the finite-element model (CalculiX beams): mesh, model part, step, calibration.

Contract: frozen, validated settings only (no deck writing, no ccx), so that
:func:`ringfold.fold` can check options without loading the FE machinery. See
:mod:`ringfold.fe.deck` for what each setting does to the deck.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from ..limits import refuse_enum_value

__all__ = ["CORNER_TURNING", "MIN_CORNER_ELEMENTS", "FEOptions", "ModelPart", "TorsionCalibration"]

#: Default corner meshing: one element per this tangent turning (rad), ...
CORNER_TURNING = math.radians(10.0)
#: ... and at least this many elements on a full corner.
MIN_CORNER_ELEMENTS = 6


class ModelPart(enum.Enum):
    """Which part of the ring the deck models (see the module docstring)."""

    _missing_ = classmethod(refuse_enum_value)

    HALF = "half"        # B -> S -> A, one mirror plane (through A and B)
    QUARTER = "quarter"  # S -> A, two mirror planes
    FULL = "full"        # the whole ring, no symmetry

    @property
    def fraction(self) -> float:
        """Fraction of the ring modelled (the ring's energy is the part's over this)."""
        return {"half": 0.5, "quarter": 0.25, "full": 1.0}[self.value]


class TorsionCalibration(enum.Enum):
    """How the torsional stiffness of the expanded beam is made to match ``GJ``.

    CalculiX expands each ``B32R`` beam into one 20-node brick per section. One brick
    across a ``4:1`` rectangle cannot represent the Saint-Venant warping function and is
    about 11 % too stiff in torsion, while its bending stiffnesses are exact. ``TWIST_TEST``
    (default) measures the expanded beam's torsion constant with a ccx twist test at the
    deck's element length and writes the deck with the effective Poisson ratio that
    gives ``G_eff J_fe = G J`` (``E`` unchanged, so ``EI1`` and ``EI2`` stay exact);
    ``NONE`` writes the true Poisson ratio.
    """

    _missing_ = classmethod(refuse_enum_value)

    TWIST_TEST = "twist-test"
    NONE = "none"


@dataclass(frozen=True)
class FEOptions:
    """Discretization and solver settings of the finite-element model.

    Parameters
    ----------
    element_size
        Largest element length in m on sides and circular arcs (default 5 mm; on the
        concave hexagon 2.5 and 10 mm gave the same packing ratio to 0.01 points).
    corner_elements
        Elements on each full corner arc of a polygon (half corners get half, rounded up).
        None (default): one per 10 deg of the corner's turning, at least 6 (the straight
        hexagon's 60 deg corners get 6, the concave ``c = -1.8`` hexagon's 163 deg corners
        17). The folded shape is sensitive to it: on the concave hexagon 6 and 12 elements
        per corner gave packing ratios 5.53 % and 5.35 % (any side element size from 2.5 to
        10 mm), the rod model 5.09 %.
    part
        :class:`ModelPart`: the symmetric half (default), the quarter or the full ring.
    step_time
        Duration of the quasi-static dynamic step in s (the fold takes ``step_time``; long
        against the ring's lowest natural period, about 0.1 s for the default specimen).
    increments
        The largest time increment is ``step_time / increments``: the fewest path points
        (90 and 180 gave peak moments within 2e-4 and the same packing ratio to 0.01 points).
    initial_increments
        The first time increment is ``step_time / initial_increments`` (default: 4 times
        ``increments``; ccx grows an increment by 1.5 after two quick ones, so the ramp
        to the largest increment takes a few increments).
    hht_alpha
        Hilber-Hughes-Taylor parameter in ``[-1/3, 0]`` (numerical damping of the
        high-frequency content).
    density
        Mass density in kg/m^3 (steel by default; only the inertia of the quasi-static
        step depends on it).
    torsion_calibration
        :class:`TorsionCalibration`.
    max_increments
        Limit on the number of increments of the step (ccx ``INC``).
    """

    element_size: float = 5e-3
    corner_elements: int | None = None
    part: ModelPart = ModelPart.HALF
    step_time: float = 100.0
    increments: int = 90
    initial_increments: int | None = None
    hht_alpha: float = -0.3
    density: float = 7850.0
    torsion_calibration: TorsionCalibration = TorsionCalibration.TWIST_TEST
    max_increments: int = 100000

    def __post_init__(self) -> None:
        for name in ("element_size", "step_time", "density"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"FEOptions.{name} must be a positive number, got {getattr(self, name)!r}")
            object.__setattr__(self, name, v)
        for name, low in (("corner_elements", 1), ("increments", 1), ("initial_increments", 1),
                          ("max_increments", 1)):
            v = getattr(self, name)
            if v is None and name in ("corner_elements", "initial_increments"):
                continue
            if isinstance(v, bool) or int(v) != v or v < low:
                raise ValueError(f"FEOptions.{name} must be an integer >= {low}, got {v!r}")
            object.__setattr__(self, name, int(v))
        if self.initial_increments is None:
            object.__setattr__(self, "initial_increments", 4 * self.increments)
        if self.initial_increments < self.increments:
            raise ValueError(f"FEOptions.initial_increments ({self.initial_increments}) must be >= increments "
                             f"({self.increments}): the first increment cannot exceed the largest")
        a = float(self.hht_alpha)
        if not (-1.0 / 3.0 - 1e-12 <= a <= 0.0):
            raise ValueError(f"FEOptions.hht_alpha {self.hht_alpha!r} is outside the allowed range [-1/3, 0]")
        object.__setattr__(self, "hht_alpha", a)
        object.__setattr__(self, "part", ModelPart(self.part))
        object.__setattr__(self, "torsion_calibration", TorsionCalibration(self.torsion_calibration))

    def corner_elements_for(self, turning: float) -> int:
        """Elements on a full corner that turns the tangent by ``turning`` rad."""
        if self.corner_elements is not None:
            return self.corner_elements
        return max(MIN_CORNER_ELEMENTS, math.ceil(abs(turning) / CORNER_TURNING - 1e-9))
