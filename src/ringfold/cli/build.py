"""Command-line values to specifications: the one builder of the command line.

Contract: turn the values of the shared ring, section and material options (mm and GPa,
:mod:`ringfold.cli.options`) into SI specifications through
:func:`ringfold.specs.build_ring`, and check that the chosen model can fold the ring
(:func:`ringfold.fold.check_applicable`). Every failure is a :class:`click.UsageError`
(exit status 2) whose message names the option and what is allowed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import click

from ..units import GPA, MM

__all__ = ["RingValues", "build_specs", "require_applicable", "usage_error"]


def usage_error(exc: Exception) -> click.UsageError:
    """A :class:`click.UsageError` with the message of a specification error."""
    return click.UsageError(str(exc))


@dataclass(frozen=True)
class RingValues:
    """The values of the ring, section and material options, as typed (mm, GPa)."""

    sides: int = 6
    circle: bool = False
    curvature: float = 0.0
    R0: float = 200.0
    corner_radius: float = 5.0
    thickness: float = 0.5
    height: float = 2.0
    E: float = 200.0
    nu: float = 0.3
    size: str = "source"
    layers: int = 1
    ring_file: Path | None = None
    eight: bool = False


def _check_positive(values: RingValues) -> None:
    for flag, value, unit in (("--R0", values.R0, "mm"), ("--corner-radius", values.corner_radius, "mm"),
                              ("--thickness", values.thickness, "mm"), ("--height", values.height, "mm"),
                              ("--E", values.E, "GPa")):
        if not (math.isfinite(value) and value > 0):
            raise click.UsageError(f"{flag} {value:g} {unit} is not allowed: it must be a positive number")
    if values.corner_radius > values.R0:
        raise click.UsageError(f"--corner-radius {values.corner_radius:g} mm is not allowed: it must lie in "
                               f"(0, R0 = {values.R0:g} mm]")
    if values.layers < 1:
        raise click.UsageError(f"--layers {values.layers} is not allowed: it must be an integer >= 1")


def build_specs(values: RingValues):
    """``(ring, section, material)`` in SI units from the option values."""
    from ..section import Material, Section
    from ..specs import RingFamily, build_ring

    _check_positive(values)
    if sum(bool(x) for x in (values.circle, values.ring_file, values.eight)) > 1:
        raise click.UsageError("choose at most one of --circle, --ring-file and --eight")
    if values.circle and values.layers > 1:
        raise click.UsageError("--circle with --layers > 1: use --polygon with --layers for coiled rings")
    if values.ring_file is not None:
        family = RingFamily.CHAIN
    elif values.eight:
        family = RingFamily.EIGHT
    elif values.circle:
        family = RingFamily.CIRCLE
    else:
        family = RingFamily.POLYGON
    try:
        ring = build_ring(family, sides=values.sides, curvature=values.curvature, R0=values.R0 * MM,
                          corner_radius=values.corner_radius * MM, size=values.size, layers=values.layers,
                          layer_offset=values.height * MM, chain=values.ring_file)
        section = Section(thickness=values.thickness * MM, height=values.height * MM)
        material = Material(youngs_modulus=values.E * GPA, poisson_ratio=values.nu)
    except (ValueError, KeyError, TypeError) as exc:
        raise usage_error(exc) from None
    return ring, section, material


def require_applicable(ring, model, options=None) -> None:
    """Exit 2 when ``model`` cannot fold ``ring`` (the message says to use ``--model der``)."""
    from ..fold import ModelNotApplicable, check_applicable

    try:
        check_applicable(ring, model, options)
    except ModelNotApplicable as exc:
        raise click.UsageError(exc.advice("use --model der (the full-ring model)")) from None
