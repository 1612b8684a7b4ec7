"""The ``ringfold`` command line: a thin layer over the Python API.

Units on the command line are the source study's: lengths in mm, ``E`` in GPa. The
Python API underneath is SI. Progress goes to stderr; ``--json`` prints only the JSON
summary on stdout. Bad input exits with status 2 and a message naming the bad value and
the allowed range.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import click

__all__ = ["main"]

MM = 1e-3
GPA = 1e9


def _spec_error(exc: Exception) -> click.UsageError:
    return click.UsageError(str(exc))


@click.group(context_settings={"help_option_names": ["-h", "--help"], "show_default": True})
@click.version_option(package_name="ringfold")
def main() -> None:
    """Snap-folding of elastic rings (ring origami)."""


def _ring_options(f):
    """``ring_section_material_options`` plus the ring families only ``fold`` knows."""
    from .cli_options import ring_section_material_options

    extra = [
        click.option("--layers", type=int, default=1, help="Layers of a coiled polygon (2: double-layer ring)."),
        click.option("--ring-file", type=click.Path(exists=True, dir_okay=False, path_type=Path), default=None,
                     help="A general ring: JSON chain of arcs and lines (see README)."),
        click.option("--eight", is_flag=True, help="The 8-shaped ring that folds into one straight-line loop."),
    ]
    for option in reversed(extra):
        f = option(f)
    return ring_section_material_options(f)


def _size_conventions():
    from .geometry import SizeConvention

    return list(SizeConvention)


def _build_specs(sides, circle, curvature, R0, corner_radius, thickness, height, E, nu, size, layers=1,
                 ring_file=None, eight=False, model="rod"):
    from .geometry import ArcChainRing, CircleRing, CoiledPolygonRing, PolygonRing, SizeConvention, eight_ring
    from .section import Material, Section

    for flag, value, unit in (("--R0", R0, "mm"), ("--corner-radius", corner_radius, "mm"),
                              ("--thickness", thickness, "mm"), ("--height", height, "mm"), ("--E", E, "GPa")):
        if not (math.isfinite(value) and value > 0):
            raise click.UsageError(f"{flag} {value:g} {unit} is not allowed: it must be a positive number")
    if corner_radius > R0:
        raise click.UsageError(f"--corner-radius {corner_radius:g} mm is not allowed: it must lie in (0, R0 = {R0:g} mm]")
    if layers < 1:
        raise click.UsageError(f"--layers {layers} is not allowed: it must be an integer >= 1")
    if sum(bool(x) for x in (circle, ring_file, eight)) > 1:
        raise click.UsageError("choose at most one of --circle, --ring-file and --eight")
    try:
        if ring_file is not None:
            ring = ArcChainRing.from_file(ring_file)
        elif eight:
            ring = eight_ring(R0=R0 * MM)
        elif circle:
            ring = CircleRing(R0=R0 * MM) if layers == 1 else None
            if ring is None:
                raise click.UsageError("--circle with --layers > 1: use --polygon with --layers for coiled rings")
        elif layers > 1:
            ring = CoiledPolygonRing(sides=sides, layers=layers, curvature=curvature, R0=R0 * MM,
                                     corner_radius=corner_radius * MM, size=SizeConvention(size),
                                     layer_offset=height * MM)
        else:
            ring = PolygonRing(sides=sides, curvature=curvature, R0=R0 * MM, corner_radius=corner_radius * MM,
                               size=SizeConvention(size))
        section = Section(thickness=thickness * MM, height=height * MM)
        material = Material(youngs_modulus=E * GPA, poisson_ratio=nu)
    except (ValueError, KeyError, TypeError) as exc:
        raise _spec_error(exc) from None
    if model in ("rod", "fe") and not ring.has_double_mirror_symmetry:
        if layers > 1 or ring_file is not None:
            raise click.UsageError(f"{ring.description} has no two mirror symmetries: the symmetric rod model "
                                   "cannot fold it; use --model der (the full-ring model)")
        raise click.UsageError(
            f"--polygon {sides}: the symmetric rod model needs an even number of sides "
            "(loading at two opposite corners with two mirror symmetries); allowed: even n >= 4, or --circle; "
            "or use --model der")
    return ring, section, material


def _format_summary(summary, out_dir: Path | None, files: dict) -> str:
    s = summary
    pct = 100.0 * s.packing_ratio if math.isfinite(s.packing_ratio) else math.nan
    lines = [
        f"ringfold: {s.description}",
        f"  status            {s.status} ({s.message})",
        f"  model             {s.extra.get('model_description', 'Kirchhoff rod')} "
        f"(alpha = {s.alpha:.4f}, beta = {s.beta:.3f})",
        f"  path              {s.path_points} points, max residual {s.max_residual:.1e}, "
        f"max frame error {s.max_frame_error:.1e}",
        f"  snapping point    M_bar = {s.peak_moment:.4f} at theta = {s.theta_at_peak:.4f} rad "
        f"({math.degrees(s.theta_at_peak):.1f} deg)",
        f"  energy at pi      U_bar = {s.energy_at_pi:.5f} (force-free folded state: {s.energy_at_pi_force_free:.5f})",
        f"  zero crossings    {', '.join(f'{t:.4f}' for t in s.zero_crossings) or 'none'} rad",
        f"  stable states     {', '.join(f'{t:.4f}' for t in s.stable_states)} rad"
        f"{'  (bistable)' if s.bistable else ''}",
        f"  energy barrier    {s.energy_barrier:.4f}" if math.isfinite(s.energy_barrier) else "  energy barrier    none",
        f"  classification    {s.state.value}",
        f"  folded shape      {s.loops} loop(s), straight sides: {'yes' if s.straight_sides else 'no'}, "
        f"self-intersecting: {'yes' if s.self_intersecting else 'no'}",
        f"  packing ratio     {pct:.2f} % of the deployed area",
    ]
    if s.admissible_curvature:
        lo, hi = s.admissible_curvature
        lines.append(f"  admissible c      [{lo:.4f}, {hi:.4f}]")
    lines.append(f"  fold time         {1e3 * s.wall_seconds:.1f} ms")
    if out_dir is not None:
        lines.append(f"  written to        {out_dir}/ ({', '.join(sorted(files))})")
    return "\n".join(lines)


@main.command()
@_ring_options
@click.option("--out", "out_dir", type=click.Path(file_okay=False, path_type=Path), default=Path("ringfold-out"),
              help="Folder for curves.csv, summary.json and the figures.")
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON on stdout (nothing else).")
@click.option("--no-figures", is_flag=True, help="Skip the figures (faster).")
@click.option("--quiet", "-q", is_flag=True, help="No progress display.")
@click.option("--model", type=click.Choice(["rod", "der", "fe"]), default="rod",
              help="rod: symmetric quarter-ring Kirchhoff rod; der: full-ring discrete rod (no symmetry assumed); "
                   "fe: CalculiX beam elements (needs ccx; minutes).")
@click.option("--nodes", type=int, default=None, help="Nodes of the full-ring model (default 240 per layer).")
@click.option("--perturbation", type=float, default=0.0,
              help="Symmetry-breaking curvature imperfection of the full-ring model, in 1/R0.")
def fold(sides, circle, curvature, R0, corner_radius, thickness, height, E, nu, size, layers, ring_file, eight,
         out_dir, as_json, no_figures, quiet, model, nodes, perturbation):
    """Fold one ring from theta = 0 to pi and summarize it.

    Example: ringfold fold --polygon 6 --curvature -1.8
    """
    ring, section, material = _build_specs(sides, circle, curvature, R0, corner_radius, thickness, height, E, nu, size,
                                           layers, ring_file, eight, model)
    from .analysis import summarize
    from .fold import Model
    from .fold import fold as fold_ring

    options = None
    if model == "der":
        from .der import DEROptions

        try:
            options = DEROptions(nodes=nodes, perturbation=perturbation)
        except ValueError as exc:
            raise _spec_error(exc) from None
    elif nodes is not None or perturbation:
        raise click.UsageError("--nodes and --perturbation apply to the full-ring model: add --model der")
    from .io import summary_to_json, write_curves_csv, write_summary_json

    show_progress = not quiet and not as_json
    if show_progress:
        click.echo(f"folding {ring.description} ...", err=True)
    t0 = time.perf_counter()
    with click.progressbar(length=1000, label="theta 0 -> pi", file=sys.stderr, show_eta=False) if show_progress \
            else _NullBar() as bar:
        last = [0]

        def progress(fraction: float) -> None:
            n = int(1000 * fraction)
            if n > last[0]:
                bar.update(n - last[0])
                last[0] = n

        result = fold_ring(ring, section, material, model=Model(model), options=options, progress=progress)
    summary = summarize(result)
    files: dict[str, Path] = {}
    out_dir.mkdir(parents=True, exist_ok=True)
    files["curves.csv"] = write_curves_csv(result, out_dir / "curves.csv")
    files["summary.json"] = write_summary_json(summary, out_dir / "summary.json")
    if not no_figures:
        from .plotting import save_figures

        for name, path in save_figures(result, out_dir).items():
            files[path.name] = path
    if as_json:
        click.echo(summary_to_json(summary))
    else:
        click.echo(_format_summary(summary, out_dir, files))
        if show_progress:
            click.echo(f"total time (with analysis and figures) {time.perf_counter() - t0:.2f} s", err=True)
    if not result.status.ok:
        sys.exit(1)


class _NullBar:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def update(self, n):
        pass


@main.command("range")
@click.option("--polygon", "sides", type=int, default=6, help="Number of sides n.")
@click.option("--size", type=click.Choice([s.value for s in _size_conventions()]), default="source")
def range_(sides, size):
    """Print the admissible side-curvature range of a regular n-gon."""
    from .geometry import SizeConvention, admissible_curvature_range

    try:
        lo, hi = admissible_curvature_range(sides, SizeConvention(size))
    except ValueError as exc:
        raise _spec_error(exc) from None
    click.echo(f"{sides}-gon, size convention '{size}': c in [{lo:.6f}, {hi:.6f}]")


@main.command()
@click.option("--size", type=click.Choice([s.value for s in _size_conventions()]), default="source")
def validate(size):
    """Run the SPEC 6 single-layer cases and print computed against reference values."""
    from .geometry import SizeConvention
    from .validation import format_table, validation_rows

    click.echo(format_table(validation_rows(SizeConvention(size))))


from .fe.cli import compare, fe  # noqa: E402
main.add_command(fe)
main.add_command(compare)

from .sweep_cli import design_map, inverse, sweep  # noqa: E402

main.add_command(sweep)
main.add_command(inverse)
main.add_command(design_map)


from .study_cli import export, study  # noqa: E402
main.add_command(study); main.add_command(export)


if __name__ == "__main__":  # pragma: no cover
    main()
