"""Ring specifications from plain values: the one builder every front end uses.

Contract: :func:`build_ring` turns a :class:`RingFamily` and plain SI values (what a
command line, a study file, a sweep design or a web form provides after unit
conversion) into the frozen ring of :mod:`ringfold.geometry`; sections and materials are
built directly (:class:`~ringfold.section.Section`, :class:`~ringfold.section.Material`).
Every value is validated by the specification classes themselves, so the errors are the
same whichever front end was used. Whether a model can fold the ring is
:func:`ringfold.fold.check_applicable`.

What this module does not do: convert units (front ends do, with :mod:`ringfold.units`),
choose models or fold.
"""

from __future__ import annotations

import enum
from collections.abc import Mapping
from pathlib import Path

from .geometry import ArcChainRing, CircleRing, CoiledPolygonRing, PolygonRing, Ring, SizeConvention, eight_ring

__all__ = ["RingFamily", "build_ring"]


class RingFamily(enum.Enum):
    """The kinds of ring a front end can ask for."""

    POLYGON = "polygon"  # regular polygon with curved sides and rounded corners (coiled when layers > 1)
    CIRCLE = "circle"    # circular ring (coiled when layers > 1)
    EIGHT = "eight"      # the 8-shaped ring that folds into one straight-line loop
    CHAIN = "chain"      # a general closed chain of arcs and lines (ring file)


def build_ring(family: RingFamily | str = RingFamily.POLYGON, *, sides: int = 6, curvature: float = 0.0,
               R0: float = 0.2, corner_radius: float = 5e-3, size: SizeConvention | str = SizeConvention.SOURCE,
               layers: int = 1, layer_offset: float = 2e-3, waist_ratio: float = 0.2,
               chain: Mapping | str | Path | None = None) -> Ring:
    """The ring of ``family`` with the given values (SI units).

    Parameters
    ----------
    family
        :class:`RingFamily`.
    sides, curvature, corner_radius, size
        Polygons: ``n``, ``c = R0 / Rn``, ``rc`` in m and the size convention.
    R0
        Size in m (polygons, circles, the 8-shaped ring; a chain carries its own).
    layers
        Layers of a coiled polygon or circle (1: single layer).
    layer_offset
        Out-of-plane separation of the layers in m (usually the strip height ``h``).
    waist_ratio
        The 8-shaped ring's waist radius over its lobe radius.
    chain
        A ring-file mapping (:meth:`~ringfold.geometry.ArcChainRing.from_dict`) or the path
        of a JSON ring file.

    Raises
    ------
    ValueError
        For values the ring classes reject (the message names the value and the allowed
        range), e.g. a curvature outside the admissible range.
    """
    family = RingFamily(family)
    size = SizeConvention(size)
    if family is RingFamily.POLYGON:
        if layers == 1:
            return PolygonRing(sides, curvature, R0, corner_radius, size)
        ring = CoiledPolygonRing(sides, layers, curvature, R0, corner_radius, size, layer_offset=layer_offset)
        ring.loading_points  # noqa: B018  (raises for layer counts without a default loading)
        return ring
    if family is RingFamily.CIRCLE:
        return CircleRing(R0=R0, layers=layers, layer_offset=layer_offset)
    if family is RingFamily.EIGHT:
        return eight_ring(R0=R0, waist_ratio=waist_ratio)
    if chain is None:
        raise ValueError("a chain ring needs its pieces: a ring-file mapping or the path of a JSON ring file")
    if isinstance(chain, Mapping):
        return ArcChainRing.from_dict(dict(chain))
    return ArcChainRing.from_file(chain)
