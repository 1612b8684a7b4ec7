"""Command line of the finite-element cross-check: ``ringfold fe export|run`` and ``ringfold compare``.

Units as everywhere on ringfold's command line: lengths in mm, ``E`` in GPa (the decks
are written in mm, N, MPa). Progress goes to stderr; ``--json`` prints only JSON on
stdout. Bad input exits with status 2 and names the value and the allowed range; a
missing ``ccx`` exits with status 2 and says how to install it.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import click

from ..units import MM
from .build import build_specs, usage_error
from .options import OUTPUT_FILE, OUTPUT_FOLDER, pop_ring_values, ring_section_material_options
from .output import (FractionBar, choose_output_folder, format_summary, prepare_output_file, prepare_output_folder,
                     write_fold_outputs)

__all__ = ["compare", "fe"]


def _specs(ring_options: dict):
    """Ring, section and material from the shared ring options (mm, GPa -> SI)."""
    return build_specs(pop_ring_values(ring_options))


def _check_mesh(ring, options) -> None:
    """Reject rings the chosen model part cannot represent, with the deck module's reason."""
    from ..fe.deck import beam_mesh

    try:
        beam_mesh(ring, options)
    except ValueError as exc:
        raise usage_error(exc) from None


def _fe_options(f):
    from ..fe.options import ModelPart, TorsionCalibration

    options = [
        click.option("--element-size", type=float, default=5.0, help="Largest element length on the sides in mm."),
        click.option("--corner-elements", type=int, default=None,
                     help="B32R elements per full corner arc [default: one per 10 deg of turning, at least 6]."),
        click.option("--part", type=click.Choice([p.value for p in ModelPart]), default="half",
                     help="Modelled part: symmetric half (one mirror plane), quarter (two) or the full ring."),
        click.option("--full-ring", is_flag=True, help="Model the full ring (same as --part full)."),
        click.option("--step-time", type=float, default=100.0, help="Duration of the quasi-static dynamic step in s."),
        click.option("--increments", type=int, default=90,
                     help="Largest time increment = step time / increments (the fewest path points)."),
        click.option("--torsion-calibration", type=click.Choice([c.value for c in TorsionCalibration]),
                     default="twist-test", help="Correct the expanded beam's torsional stiffness (needs ccx)."),
        click.option("--ccx", "ccx_path", type=str, default=None,
                     help="CalculiX executable (default: $RINGFOLD_CCX, then ccx on PATH)."),
    ]
    for option in reversed(options):
        f = option(f)
    return f


def _options(element_size, corner_elements, part, full_ring, step_time, increments, torsion_calibration):
    from ..fe.options import FEOptions

    try:
        return FEOptions(element_size=element_size * MM, corner_elements=corner_elements,
                         part="full" if full_ring else part, step_time=step_time, increments=increments,
                         torsion_calibration=torsion_calibration)
    except ValueError as exc:
        raise usage_error(exc) from None


def _find_ccx(ccx_path):
    from ..fe.run import CcxNotFound, find_ccx

    try:
        return find_ccx(ccx_path)
    except CcxNotFound as exc:
        raise usage_error(exc) from None


@click.group(context_settings={"help_option_names": ["-h", "--help"], "show_default": True})
def fe():
    """Finite-element cross-check through CalculiX (ccx): export a deck, or run it."""


@fe.command("export")
@ring_section_material_options
@_fe_options
@click.option("--out", "out_path", type=OUTPUT_FILE, default=Path("ring.inp"),
              help="Deck file to write (.inp).")
def export(out_path, element_size, corner_elements, part, full_ring, step_time, increments, torsion_calibration,
           ccx_path, **ring_kwargs):
    """Write the CalculiX/Abaqus input deck of a fold.

    The torsion calibration runs a small twist test through ccx (0.1 s); without ccx use
    --torsion-calibration none (the deck then has the true Poisson ratio and a beam about
    11 % too stiff in torsion). Example: ringfold fe export --polygon 6 -c -1.8 --out ring.inp
    """
    ring, section, material = _specs(ring_kwargs)
    options = _options(element_size, corner_elements, part, full_ring, step_time, increments, torsion_calibration)
    _check_mesh(ring, options)
    prepare_output_file(out_path)
    from ..fe.deck import fold_deck
    from ..fe.options import TorsionCalibration
    from ..results import Loading

    nu = None
    if options.torsion_calibration is TorsionCalibration.TWIST_TEST:
        from ..fe.calibration import CalibrationError, calibrate_torsion

        exe = _find_ccx(ccx_path)
        try:
            cal = calibrate_torsion(section, material, options.element_size, ccx=exe)
        except CalibrationError as exc:
            raise click.ClickException(f"the torsion calibration with {exe} failed: {exc}") from None
        nu = cal.poisson_ratio
        click.echo(f"torsion calibration: expanded beam GJ_fe/GJ = {cal.stiffness_ratio:.4f}; deck nu = {nu:.4f} "
                   f"(check: GJ off by {100 * cal.check_error:+.3f} %)", err=True)
    deck = fold_deck(ring, section, material, Loading(), options, poisson_ratio=nu)
    path = deck.write(out_path)
    click.echo(f"wrote {path} ({deck.mesh.element_count} B32R elements, {deck.mesh.node_count} nodes, "
               f"{options.part.value} ring)")


def _check_timeout(timeout) -> None:
    if timeout is not None and not (math.isfinite(timeout) and timeout > 0):
        raise click.UsageError(f"--timeout {timeout:g} is not allowed: it must be a positive number of seconds")


def _run_fe(ring, section, material, options, exe, folder, timeout, show):
    from ..fe.calibration import CalibrationError
    from ..fe.solve import solve

    if show:
        click.echo(f"finite elements: {ring.description}, {options.part.value} ring ...", err=True)
    with FractionBar(show, "ccx: theta 0 -> pi", eta=True) as bar:
        try:
            return solve(ring, section, material, options=options, ccx=exe, folder=folder, timeout=timeout,
                         progress=bar)
        except CalibrationError as exc:
            raise click.ClickException(f"the torsion calibration with {exe} failed: {exc}") from None


def _fe_extra(result) -> dict:
    d = result.model_data
    cal = d.get("calibration")
    return {
        "model": "fe",
        "elements": d["mesh"].element_count,
        "part": d["mesh"].part.value,
        "deck_poisson_ratio": d["poisson_ratio"],
        "torsion_stiffness_ratio": cal.stiffness_ratio if cal is not None else None,
        "increments": d["increments"],
        "newton_iterations": d["newton_iterations"],
        "max_kinetic_to_strain": d["max_kinetic_to_strain"],
        "ccx_seconds": d["ccx_seconds"],
        "ccx_cpu_seconds": d["ccx_cpu_seconds"],
    }


def _fe_summary_lines(result) -> dict:
    """The FE model's own lines of the fold summary (model, path, torsion calibration, ccx time)."""
    x = _fe_extra(result)
    cal = ("none" if x["torsion_stiffness_ratio"] is None else
           f"twist test, GJ_fe/GJ = {x['torsion_stiffness_ratio']:.4f} -> deck nu = {x['deck_poisson_ratio']:.4f}")
    return {
        "model_line": f"CalculiX B32R, {x['part']} ring, {x['elements']} elements",
        "path_line": f"{len(result.path)} points ({x['increments']} increments, {x['newton_iterations']} Newton "
                     f"iterations), max kinetic/strain energy {x['max_kinetic_to_strain']:.1e}",
        "extra_lines": (f"  torsion           {cal}",
                        f"  ccx time          {x['ccx_seconds']:.1f} s wall, {x['ccx_cpu_seconds']:.1f} s CPU"),
    }


@fe.command("run")
@ring_section_material_options
@_fe_options
@click.option("--out", "out_dir", type=OUTPUT_FOLDER, default=None,
              help="Folder for curves.csv, summary.json, the figures and ccx's files (in ccx/) [default: "
                   "ringfold-out/<ring>-fe/; a default folder never replaces another design's files].")
@click.option("--timeout", type=float, default=None, help="Stop ccx after this many seconds (path kept).")
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON on stdout (nothing else).")
@click.option("--no-figures", is_flag=True, help="Skip the figures.")
@click.option("--quiet", "-q", is_flag=True, help="No progress display.")
def run(out_dir, timeout, as_json, no_figures, quiet, element_size, corner_elements, part, full_ring, step_time,
        increments, torsion_calibration, ccx_path, **ring_kwargs):
    """Fold one ring with CalculiX and summarize it like `ringfold fold`.

    Runs of the default mesh take a few minutes on one core. Example:
    ringfold fe run --polygon 6 --curvature -1.8 --element-size 5 --out fe-out
    """
    ring, section, material = _specs(ring_kwargs)
    options = _options(element_size, corner_elements, part, full_ring, step_time, increments, torsion_calibration)
    _check_mesh(ring, options)
    exe = _find_ccx(ccx_path)
    _check_timeout(timeout)
    from ..provenance import fold_inputs, result_provenance
    from ..results import Model
    from ..specs import design_label

    out_dir, replaced = choose_output_folder(out_dir, f"{design_label(ring)}-fe",
                                             fold_inputs(ring, section, material, Model.FE))
    prepare_output_folder(out_dir)
    if replaced and not as_json:
        click.echo(f"note: {replaced}", err=True)
    from ..analysis import summarize
    from ..io import summary_to_json

    show = not quiet and not as_json
    t0 = time.perf_counter()
    result = _run_fe(ring, section, material, options, exe, out_dir / "ccx", timeout, show)
    summary = summarize(result)
    extra = _fe_extra(result)
    extra["provenance"] = result_provenance(result)
    files = write_fold_outputs(result, summary, out_dir, figures=not no_figures, **extra)
    if as_json:
        click.echo(summary_to_json(summary, **extra))
    else:
        click.echo(format_summary(summary, title="ringfold fe", out_dir=out_dir, files=list(files),
                                  **_fe_summary_lines(result)))
        if show:
            click.echo(f"total time (with calibration, analysis and figures) {time.perf_counter() - t0:.1f} s", err=True)
    if not result.status.ok:
        sys.exit(1)


@click.command()
@ring_section_material_options
@_fe_options
@click.option("--out", "out_dir", type=OUTPUT_FOLDER, default=None,
              help="Folder for comparison.json, comparison.png and ccx's files [default: "
                   "ringfold-out/<ring>-compare/; a default folder never replaces another design's files].")
@click.option("--no-fe", is_flag=True, help="Compare the rod and full-ring models only (no ccx run).")
@click.option("--timeout", type=float, default=None, help="Stop ccx after this many seconds (path kept).")
@click.option("--json", "as_json", is_flag=True, help="Print the comparison as JSON on stdout (nothing else).")
@click.option("--quiet", "-q", is_flag=True, help="No progress display.")
def compare(out_dir, no_fe, timeout, as_json, quiet, element_size, corner_elements, part, full_ring, step_time,
            increments, torsion_calibration, ccx_path, **ring_kwargs):
    """Overlay the rod, full-ring and finite-element folds of one ring and print their differences.

    The full-ring model is included when ringfold provides it (skipped with a note
    otherwise). Example: ringfold compare --polygon 6 --curvature 0 --element-size 5
    """
    ring, section, material = _specs(ring_kwargs)
    options = _options(element_size, corner_elements, part, full_ring, step_time, increments, torsion_calibration)
    _check_mesh(ring, options)
    exe = None if no_fe else _find_ccx(ccx_path)
    _check_timeout(timeout)
    from ..provenance import fold_inputs, provenance
    from ..specs import design_label

    inputs = fold_inputs(ring, section, material, "compare")
    inputs["fe_options"] = None if no_fe else options
    out_dir, replaced = choose_output_folder(out_dir, f"{design_label(ring)}-compare", inputs)
    prepare_output_folder(out_dir)
    if replaced and not as_json:
        click.echo(f"note: {replaced}", err=True)
    from ..compare import compare as compare_results
    from ..compare import format_comparison
    from ..fold import ModelNotApplicable
    from ..fold import fold as fold_ring
    from ..io import json_ready
    from ..files import write_text_atomic
    from ..plotting.compare import plot_comparison
    from ..plotting.style import save_figure
    from ..results import Model

    show = not quiet and not as_json
    results, notes = {}, []
    try:
        with FractionBar(show, "rod model    theta 0 -> pi") as bar:
            results["rod"] = fold_ring(ring, section, material, model=Model.ROD, progress=bar)
    except ModelNotApplicable as exc:
        raise click.UsageError(f"the rod model cannot fold this ring: {exc.reason}") from None
    try:
        with FractionBar(show, "full ring    theta 0 -> pi", eta=True) as bar:
            results["der"] = fold_ring(ring, section, material, model=Model.DER, progress=bar)
    except (ValueError, NotImplementedError) as exc:
        notes.append(f"full-ring model skipped: {exc}")
    if not no_fe:
        results["fe"] = _run_fe(ring, section, material, options, exe, out_dir / "ccx", timeout, show)
        if not results["fe"].status.ok:
            notes.append(f"finite elements: {results['fe'].message}")
    table = compare_results(results, reference="rod", notes=tuple(notes))
    fig = plot_comparison(results)
    save_figure(fig, out_dir / "comparison.png")
    block = provenance(inputs, computed_by={name: f"ringfold {r.version}" for name, r in results.items()},
                       model_options={name: r.options for name, r in results.items()})
    document = json.dumps(json_ready({**table.to_dict(), "provenance": block}), indent=2)
    write_text_atomic(out_dir / "comparison.json", document + "\n")
    if as_json:
        click.echo(document)
    else:
        click.echo(format_comparison(table))
        click.echo(f"  written to {out_dir}/ (comparison.json, comparison.png)")
    if any(not r.status.ok for r in results.values()):
        sys.exit(1)
