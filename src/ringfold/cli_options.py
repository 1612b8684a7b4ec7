"""Command-line options shared by several ``ringfold`` commands (mm and GPa).

Contract: click decorators only; importing this module imports no command, so any CLI
module can use it without circular imports.
"""

from __future__ import annotations

import click

from .geometry import SizeConvention

__all__ = ["ring_section_material_options"]


def ring_section_material_options(f):
    """The ring, section and material options of ``ringfold fold`` (same names, units, defaults)."""
    options = [
        click.option("--polygon", "sides", type=int, default=6, help="Number of sides n of the regular polygon."),
        click.option("--circle", is_flag=True, help="Fold a circular ring instead of a polygon."),
        click.option("--curvature", "-c", type=float, default=0.0, help="Normalized side curvature c = R0/Rn (<0 concave)."),
        click.option("--R0", "R0", type=float, default=200.0, help="Size R0 in mm (circumradius of the straight polygon)."),
        click.option("--corner-radius", type=float, default=5.0, help="Corner radius rc in mm."),
        click.option("--thickness", type=float, default=0.5, help="Strip thickness t in mm (in the ring's plane)."),
        click.option("--height", type=float, default=2.0, help="Strip height h in mm (out of the ring's plane)."),
        click.option("--E", "E", type=float, default=200.0, help="Young's modulus E in GPa."),
        click.option("--nu", type=float, default=0.3, help="Poisson's ratio."),
        click.option("--size", type=click.Choice([s.value for s in SizeConvention]), default="source",
                     help="Size convention of curved polygons (SPEC 1)."),
    ]
    for option in reversed(options):
        f = option(f)
    return f
