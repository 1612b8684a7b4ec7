"""The full-ring discrete elastic rod (SPEC section 5)."""

from .model import DEROptions, DiscreteRingProblem

__all__ = ["DEROptions", "DiscreteRingProblem"]
