"""``ringfold template``: the deployed ring drawn 1:1 to build it (SVG, DXF, PDF)."""

from __future__ import annotations

from pathlib import Path

import click

from .build import build_specs, given_options
from .options import OUTPUT_FOLDER, pop_ring_values, ring_family_options
from .output import DEFAULT_ROOT, prepare_output_folder

__all__ = ["template"]

FORMATS = ("svg", "dxf", "pdf", "bends")


@click.command()
@ring_family_options
@click.option("--out", "out_dir", type=OUTPUT_FOLDER, default=None,
              help="Folder for the templates [default: ringfold-out/<ring>-template/].")
@click.option("--format", "formats", type=click.Choice(FORMATS), multiple=True,
              help="Formats to write; repeatable [default: all]. bends: the rest shape as bender steps (CSV).")
@click.option("--bend-step", type=float, default=None,
              help="Longest feed between two bends of the bend table, in mm [default: 5].")
def template(out_dir, formats, bend_step, **ring_options):
    """Draw the deployed ring 1:1 (mm) with its loading points, the joint and a scale bar.

    SVG and DXF hold the centreline as exact arcs and lines (for a laser cutter or a CAD
    program); the PDF is a page of the ring's size (print at 100 %). The joint where the
    strip's ends meet is marked at s = L/4, midway between the loading corners. bends.csv
    lists the steps a wire or strip bender takes to make the strip's rest shape, from the
    joint round: feed (mm), rotate about the strip's axis (degrees), bend (degrees).

    Example: ringfold template --polygon 6 --curvature -1.8
    """
    ring, _, _ = build_specs(pop_ring_values(ring_options), given_options())
    from ..plotting.template import write_template_pdf
    from ..specs import design_label
    from ..template import BEND_STEP_MM, bend_table, write_bend_table, write_dxf, write_svg

    step = BEND_STEP_MM if bend_step is None else bend_step
    formats = formats or FORMATS
    if "bends" in formats:
        try:
            bend_table(ring, step)
        except ValueError as exc:
            raise click.BadParameter(str(exc), param_hint="--bend-step") from None
    out = Path(out_dir) if out_dir is not None else DEFAULT_ROOT / f"{design_label(ring)}-template"
    prepare_output_folder(out)
    writers = {"svg": write_svg, "dxf": write_dxf, "pdf": write_template_pdf,
               "bends": lambda r, p: write_bend_table(r, p, step)}
    names = {"bends": "bends.csv"}
    written = [writers[f](ring, out / names.get(f, f"template.{f}")) for f in formats]
    click.echo(f"{ring.description}: centreline {ring.length * 1e3:.3f} mm, enclosed area {ring.area * 1e6:.1f} mm^2")
    click.echo(f"written to {out}/ ({', '.join(p.name for p in written)})")
