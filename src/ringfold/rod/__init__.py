"""The symmetric quarter-ring Kirchhoff rod model (SPEC section 3)."""

from .model import QuarterRodProblem, RodOptions, SymmetricEnd

__all__ = ["QuarterRodProblem", "RodOptions", "SymmetricEnd"]
