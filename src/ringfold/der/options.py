"""Options of the full-ring discrete rod: mesh, stretching stiffness, imperfection, stability.

Contract: frozen, validated settings only (no kernels are loaded by importing this
module), so that :func:`ringfold.fold` can check options without compiling anything.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..geometry import Ring

__all__ = ["DEROptions"]


@dataclass(frozen=True)
class DEROptions:
    """Discretization of the full-ring model.

    Parameters
    ----------
    nodes
        Target number of nodes of the whole ring (default: 240 per layer).
    max_edge_turning
        Largest natural tangent turning across one edge in rad (resolves the corners).
    stretch_stiffness
        ``EA R0^2 / GJ`` for extension and shear; ``None`` uses the section's ``E t h``.
    perturbation
        Amplitude, in ``1 / R0``, of a symmetry-breaking imperfection
        ``perturbation * sin(2 pi s / L_ring + pi / 4)`` added to the natural in-plane
        curvature (the phase breaks both mirrors and the half-turn symmetry)
        (0: a perfect ring; small values such as 1e-3 let asymmetric paths be found).
    stability
        Compute the lowest eigenvalues of the constrained Hessian at every path point.
    """

    nodes: int | None = None
    max_edge_turning: float = 0.15
    stretch_stiffness: float | None = None
    perturbation: float = 0.0
    stability: bool = True

    def __post_init__(self) -> None:
        if self.nodes is not None and (isinstance(self.nodes, bool) or int(self.nodes) < 12):
            raise ValueError(f"DEROptions.nodes must be an integer >= 12, got {self.nodes!r}")
        if not (math.isfinite(self.max_edge_turning) and 0 < self.max_edge_turning <= 1.0):
            raise ValueError(f"DEROptions.max_edge_turning {self.max_edge_turning!r} is outside (0, 1] rad")
        if self.stretch_stiffness is not None and not (self.stretch_stiffness > 0):
            raise ValueError(f"DEROptions.stretch_stiffness must be positive, got {self.stretch_stiffness!r}")
        if not math.isfinite(self.perturbation):
            raise ValueError(f"DEROptions.perturbation must be finite, got {self.perturbation!r}")

    def refined(self, factor: float, ring: Ring) -> "DEROptions":
        """A copy with ``factor`` times as many nodes (and finer corners)."""
        n = self.node_count(ring)
        return DEROptions(int(round(n * factor)), self.max_edge_turning / factor, self.stretch_stiffness,
                          self.perturbation, self.stability)

    def node_count(self, ring: Ring) -> int:
        return int(self.nodes) if self.nodes is not None else 240 * ring.layers
