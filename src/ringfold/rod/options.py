"""Options of the symmetric quarter-ring rod model: RK4 step limits and the condition at ``S``.

Contract: frozen, validated settings only (no kernels are loaded by importing this
module), so that :func:`ringfold.fold` can check options without compiling anything.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from ..limits import refuse_enum_value

__all__ = ["RodOptions", "SymmetricEnd"]


class SymmetricEnd(enum.Enum):
    """Force condition imposed at the symmetric end ``S``.

    ``FORCE_FREE`` imposes ``N = 0`` there (and drops ``N1 = N2 = 0`` at the loading point,
    then implied): equivalent on the symmetric path and free of the rank loss of the
    literal conditions when the section at ``S`` has turned by 90 degrees (SPEC 7).
    ``LITERAL`` imposes the conditions as written in SPEC 3 (``N2 = 0`` at ``S``,
    ``N1 = N2 = 0`` at ``A``).
    """

    _missing_ = classmethod(refuse_enum_value)

    FORCE_FREE = "force_free"
    LITERAL = "literal"


@dataclass(frozen=True)
class RodOptions:
    """Discretization of the rod model.

    Parameters
    ----------
    max_step_length
        Largest RK4 step as a fraction of ``R0``.
    max_step_turning
        Largest natural tangent turning per RK4 step (rad); limits steps in the short,
        sharply curved corners (SPEC 7).
    min_steps
        Fewest RK4 steps on any non-empty segment.
    symmetric_end
        :class:`SymmetricEnd` condition.
    """

    max_step_length: float = 0.05
    max_step_turning: float = 0.1
    min_steps: int = 2
    symmetric_end: SymmetricEnd = SymmetricEnd.FORCE_FREE

    def __post_init__(self) -> None:
        for name in ("max_step_length", "max_step_turning"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"RodOptions.{name} must be positive, got {v!r}")
        if int(self.min_steps) < 1:
            raise ValueError(f"RodOptions.min_steps must be >= 1, got {self.min_steps!r}")
        object.__setattr__(self, "symmetric_end", SymmetricEnd(self.symmetric_end))

    def refined(self, factor: float) -> "RodOptions":
        """A copy with both step limits divided by ``factor``."""
        return RodOptions(self.max_step_length / factor, self.max_step_turning / factor,
                          self.min_steps, self.symmetric_end)
