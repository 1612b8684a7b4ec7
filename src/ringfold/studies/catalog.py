"""The source study's cases (SPEC 6): curvatures, reported values and the built-in studies.

Contract: data and the functions that turn it into :class:`~ringfold.studies.study.Study`
objects. Where a listed curvature lies outside this package's admissible range for the
chosen size convention, :func:`clamp_to_admissible` gives the package's own limit and a
note saying so; the studies carry that note.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from ..geometry import SizeConvention, admissible_curvature_range, format_range
from ..results import Model
from ..section import Section
from ..specs import RingFamily, build_ring
from ..units import MM
from .study import DEFAULT_NODES_PER_LAYER, Study, StudyCase, StudySpecError

__all__ = ["BUILTIN_STUDIES", "DOUBLE_LAYER_CASES", "REPORTED_FE", "SPEC_SINGLE_LAYER_CASES", "builtin_study",
           "clamp_to_admissible"]

#: Curvatures of the source study's single-layer cases (SPEC 6 table).
SPEC_SINGLE_LAYER_CASES: dict[int, tuple[float, ...]] = {
    6: (-2.1, -1.8, -1.0, 0.0, 2.0, 3.0),
    8: (-2.87, -1.94, 0.0, 2.0, 3.63),
}

#: Values the source study reports from 3D finite elements: (sides, c) -> {quantity: value}
REPORTED_FE: dict[tuple[int, float], dict[str, object]] = {
    (6, 0.0): {"packing_ratio": 0.106, "loops": 3},
    (6, -1.8): {"packing_ratio": 0.041, "loops": 3, "straight_sides": True},
}

#: Curvatures of the source study's double-layer cases (SPEC 6 table).
DOUBLE_LAYER_CASES: dict[int, tuple[float, ...]] = {
    4: (-1.28, -1.0, 0.0, 1.0, 2.0, 2.42),
    6: (-2.1, -2.0, -1.0, 0.0, 2.0, 3.0),
}

#: The studies :func:`builtin_study` knows, with their titles.
BUILTIN_STUDIES: dict[str, str] = {
    "hexagon": "Single-layer hexagonal rings",
    "octagon": "Single-layer octagonal rings",
    "double-square": "Double-layer square rings",
    "double-hexagon": "Double-layer hexagonal rings",
    "eight": "The 8-shaped ring",
}


def clamp_to_admissible(sides: int, curvature: float, size: SizeConvention) -> tuple[float, str]:
    """The curvature to run and a note when the listed one had to be clamped."""
    low, high = admissible_curvature_range(sides, size)
    if curvature < low:
        return low, (f"listed c = {curvature:g} is below this package's limit; ran the limit, c = "
                     f"{math.ceil(low * 1e6) / 1e6:.6f} (rounded inward)")
    if curvature > high:
        return high, (f"listed c = {curvature:g} is above this package's limit; ran the limit, c = "
                      f"{math.floor(high * 1e6) / 1e6:.6f} (rounded inward)")
    return curvature, ""


def _polygon_cases(sides: int, curvatures: Sequence[float], layers: int, models: tuple[Model, ...],
                   section: Section, size: SizeConvention) -> tuple[StudyCase, ...]:
    cases = []
    for listed in curvatures:
        c, note = clamp_to_admissible(sides, listed, size)
        ring = build_ring(RingFamily.POLYGON, sides=sides, curvature=c, size=size, layers=layers,
                          layer_offset=section.height)
        reported = REPORTED_FE.get((sides, listed), {}) if layers == 1 else {}
        label = f"c = {listed:g}"
        if note:
            low, high = admissible_curvature_range(sides, size)
            note += f" (admissible range under the '{size.value}' size convention: {format_range(low, high)})"
        cases.append(StudyCase(label, ring, models, listed, note, reported))
    return tuple(cases)


def builtin_study(name: str, *, nodes_per_layer: int = DEFAULT_NODES_PER_LAYER) -> Study:
    """One of the source study's studies (SPEC 6 table), by name.

    ``hexagon`` and ``octagon``: single-layer rings, folded with the rod and the
    full-ring model; ``double-square`` and ``double-hexagon``: double-layer rings, full-ring
    model only; ``eight``: the 8-shaped ring, both models.

    Raises
    ------
    StudySpecError
        For an unknown name (the message lists the allowed ones).
    """
    section, size = Section(), SizeConvention.SOURCE
    both = (Model.ROD, Model.DER)
    notes: tuple[str, ...] = ()
    if name == "hexagon":
        cases = _polygon_cases(6, SPEC_SINGLE_LAYER_CASES[6], 1, both, section, size)
    elif name == "octagon":
        cases = _polygon_cases(8, SPEC_SINGLE_LAYER_CASES[8], 1, both, section, size)
    elif name in ("double-square", "double-hexagon"):
        sides = 4 if name == "double-square" else 6
        cases = _polygon_cases(sides, DOUBLE_LAYER_CASES[sides], 2, (Model.DER,), section, size)
        notes = (f"double-layer rings: one rod running twice round the {sides}-gon, layers {section.height / MM:g} mm "
                 "apart out of plane at the loading corner; loaded at corner A of both layers, turning in opposite "
                 "senses; the symmetric rod model does not apply",)
    elif name == "eight":
        ring = build_ring(RingFamily.EIGHT)
        cases = (StudyCase("8-shaped ring", ring, both),)
        notes = (f"{ring.description}: two circular lobes joined by concave waists, loaded at the waists "
                 "(designed to fold into one straight-line loop)",)
    else:
        raise StudySpecError(f"unknown study {name!r}; allowed: {', '.join([*BUILTIN_STUDIES, 'all'])}")
    return Study(name, BUILTIN_STUDIES[name], cases, section=section, nodes_per_layer=nodes_per_layer, notes=notes)
