"""Options of the full-ring discrete rod: mesh, stretching stiffness, imperfection, stability,
self-contact.

Contract: frozen, validated settings only (no kernels are loaded by importing this
module), so that :func:`ringfold.fold` can check options without compiling anything.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, replace

from ..geometry import Ring

__all__ = ["ContactOptions", "DEROptions"]


@dataclass(frozen=True)
class ContactOptions:
    """Self-contact of the strip (SPEC 8): a smooth barrier between non-neighbouring edges.

    See :mod:`ringfold.der.contact` for the formulation.

    Parameters
    ----------
    distance
        Centreline distance at which two strands touch, in m: ``(in_plane, out_of_plane)``,
        side by side in the ring's plane (along ``e2``) and stacked out of it (along
        ``e1``); one number is a capsule (the same in every direction). ``None`` (the
        default): the section's ``(t, h)``.
    barrier_width
        Range of the barrier as a fraction of the contact distance: a pair pushes apart
        once its gap is below ``barrier_width`` times its contact distance (default 0.5,
        at most 2). Smaller values enforce the contact distance more tightly (the gaps
        of pressed strands scale with it; the results converge linearly) at the price of
        a barrier whose Hessian changes over a shorter length, which Newton steps driven
        by the ring's soft modes overshoot more often.
    force_scale
        ``F_c`` in ``GJ / R0^2``: a pair in in-plane contact pushes with about ``1.2 F_c``
        at half the barrier width and with ``F_c width t / gap`` at small gaps (default 1,
        the order of the ring's own internal forces, ``M_bar / R0``; a contact far
        stronger than ``F_c`` sits deep in the barrier, where Newton has little room).
    """

    distance: float | tuple[float, float] | None = None
    barrier_width: float = 0.5
    force_scale: float = 1.0

    def __post_init__(self) -> None:
        d = self.distance
        if d is not None:
            scalar = isinstance(d, numbers.Real) and not isinstance(d, bool)
            pair = (d, d) if scalar else (tuple(d) if isinstance(d, (tuple, list)) else ())
            if len(pair) != 2 or not all(isinstance(v, numbers.Real) and not isinstance(v, bool)
                                         and math.isfinite(v) and v > 0 for v in pair):
                raise ValueError(f"ContactOptions.distance must be a positive length in m or a pair "
                                 f"(in_plane, out_of_plane) of them, got {d!r}")
            object.__setattr__(self, "distance", (float(pair[0]), float(pair[1])))
        if not (math.isfinite(self.barrier_width) and 0 < self.barrier_width <= 2.0):
            raise ValueError(f"ContactOptions.barrier_width {self.barrier_width!r} is outside (0, 2]")
        if not (math.isfinite(self.force_scale) and self.force_scale > 0):
            raise ValueError(f"ContactOptions.force_scale must be positive, got {self.force_scale!r}")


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
    contact
        Self-contact (:class:`ContactOptions`; ``True`` for the defaults); ``None`` (the
        default) lets strands pass through each other, as without contact.
    """

    nodes: int | None = None
    max_edge_turning: float = 0.15
    stretch_stiffness: float | None = None
    perturbation: float = 0.0
    stability: bool = True
    contact: ContactOptions | None = None

    def __post_init__(self) -> None:
        if self.contact is True:
            object.__setattr__(self, "contact", ContactOptions())
        elif self.contact is False:
            object.__setattr__(self, "contact", None)
        elif self.contact is not None and not isinstance(self.contact, ContactOptions):
            raise ValueError(f"DEROptions.contact must be ContactOptions, True or None, got {self.contact!r}")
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
        return replace(self, nodes=int(round(n * factor)), max_edge_turning=self.max_edge_turning / factor)

    def node_count(self, ring: Ring) -> int:
        return int(self.nodes) if self.nodes is not None else 240 * ring.layers
