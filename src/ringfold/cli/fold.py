"""``ringfold fold``, ``ringfold range`` and ``ringfold validate``: one ring, its range, the checks.

Contract: thin layers over :func:`ringfold.fold`, :func:`ringfold.analysis.summarize`,
:func:`ringfold.geometry.admissible_curvature_range` and
:mod:`ringfold.studies.validation`. Units on the command line are mm and GPa; ``--json``
prints only the JSON summary on stdout; bad input exits with status 2 and names the
value and what is allowed; a fold that does not complete exits with status 1 after
writing what it has.
"""

from __future__ import annotations

import math
import sys
import time

import click

from ..conventions import SizeConvention
from ..limits import format_range
from .build import CLI_NAMES, build_specs, given_options, require_applicable, usage_error
from .figures import figure_process
from .options import OUTPUT_FOLDER, pop_ring_values, ring_family_options
from .output import (FractionBar, announce_compile, choose_output_folder, format_summary, passage_angles,
                     prepare_output_folder, write_fold_outputs)

__all__ = ["REFINE_RANGE", "fold", "range_", "validate"]

#: Allowed values of ``--refine`` (coarser than a quarter of the default resolves no corner;
#: finer than 16 times costs hours).
REFINE_RANGE = (0.25, 16.0)


@click.command()
@ring_family_options
@click.option("--out", "out_dir", type=OUTPUT_FOLDER, default=None,
              help="Folder for curves.csv, summary.json and the figures [default: ringfold-out/<ring>-<model>/, "
                   "e.g. ringfold-out/6-gon_c-1.8-rod/; a default folder never replaces another design's files].")
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON on stdout (nothing else).")
@click.option("--no-figures", is_flag=True, help="Skip the figures (faster).")
@click.option("--quiet", "-q", is_flag=True, help="No progress display.")
@click.option("--model", type=click.Choice(["rod", "der", "fe"]), default="rod",
              help="rod: symmetric quarter-ring Kirchhoff rod; der: full-ring discrete rod (no symmetry assumed); "
                   "fe: CalculiX beam elements (needs ccx; minutes).")
@click.option("--nodes", type=int, default=None,
              help="Target nodes of the whole full-ring mesh (default 240 per layer). The corners' resolution (at "
                   "most 0.15 rad of natural turning per edge) does not change with it: --refine refines both.")
@click.option("--refine", type=float, default=None,
              help="Accuracy knob of the rod and full-ring models: K times finer everywhere (full ring: K times the "
                   "nodes and K times finer corners; rod: K times shorter integration steps). K in [0.25, 16]; "
                   "halve the error of a full-ring fold (second order) with K = 1.41.")
@click.option("--perturbation", type=float, default=0.0,
              help="Symmetry-breaking curvature imperfection of the full-ring model, in 1/R0.")
@click.option("--contact", is_flag=True,
              help="Self-contact in the full-ring model: strands touch at t side by side and h stacked instead of "
                   "passing through each other (slower, about 3 times).")
@click.option("--contact-width", type=float, default=None,
              help="Barrier range of the contact as a fraction of the contact distance, in (0, 2] (default 0.5).")
@click.option("--contact-force", type=float, default=None,
              help="Force scale of the contact barrier in GJ/R0^2 (default 1).")
@click.option("--load", "load_texts", multiple=True, metavar="LOAD",
              help="A prescribed quantity instead of the bending angle at the two loading corners (repeat for "
                   "several, all driven by one load parameter lambda from 0 to --load-end; full-ring model only). "
                   "rotation:s=S[,sense=+1|-1][,rate=RAD] turns the frame at arc length S (a fraction of the "
                   "ring length from corner A, in [0, 1)) about its tangent by sense*RAD*lambda (defaults "
                   "sense=-1, rate=1; rate=0 clamps it); displacement:s=S,direction=E1,E2,E3[,amount=A]"
                   "[,across=held|free] moves the point at S by A*lambda R0 along the direction (ring frame: E1 out "
                   "of the plane, corner A on +E3; default amount=1; amount=0 pins it), held across it (default) or, "
                   "for a direction along an axis, sliding freely across it. Example: --load "
                   "displacement:s=0,direction=0,0,-1,amount=0.3 --load displacement:s=0.5,direction=0,0,1,amount=0.3")
@click.option("--load-end", type=float, default=None,
              help="End value of the load parameter lambda of --load, in (0, 1000] (default 1).")
def fold(out_dir, as_json, no_figures, quiet, model, nodes, refine, perturbation, contact, contact_width,
         contact_force, load_texts, load_end, **ring_options):
    """Fold one ring from theta = 0 to pi and summarize it.

    Example: ringfold fold --polygon 6 --curvature -1.8
    """
    with figure_process(not no_figures) as drawer:  # loads matplotlib while the command checks and folds
        _fold(out_dir, as_json, no_figures, quiet, model, nodes, refine, perturbation, contact, contact_width,
              contact_force, load_texts, load_end, drawer, ring_options)


def _fold(out_dir, as_json, no_figures, quiet, model, nodes, refine, perturbation, contact, contact_width,
          contact_force, load_texts, load_end, drawer, ring_options):
    """The fold command, its figures drawn by ``drawer`` if one started."""
    ring, section, material = build_specs(pop_ring_values(ring_options), given_options())
    loading = _loading(load_texts, load_end)
    from ..analysis import summarize
    from ..fold import fold as fold_ring
    from ..io import summary_to_json
    from ..results import Model

    model = Model(model)
    options = None
    if refine is not None and not (math.isfinite(refine) and REFINE_RANGE[0] <= refine <= REFINE_RANGE[1]):
        raise click.UsageError(f"--refine {refine:g} is not allowed: it must be a number in "
                               f"[{REFINE_RANGE[0]:g}, {REFINE_RANGE[1]:g}]")
    if refine is not None and model is Model.FE:
        raise click.UsageError("--refine applies to the rod and full-ring models; for --model fe refine the mesh "
                               "with ringfold fe run --element-size and --corner-elements")
    if (contact_width is not None or contact_force is not None) and not contact:
        raise click.UsageError("--contact-width and --contact-force set up the contact: add --contact")
    if model is Model.DER:
        from ..der import ContactOptions, DEROptions

        try:
            contact_options = None
            if contact:
                contact_options = ContactOptions(**{k: v for k, v in (("barrier_width", contact_width),
                                                                      ("force_scale", contact_force)) if v is not None})
            options = DEROptions(nodes=nodes, perturbation=perturbation, contact=contact_options)
            if refine is not None:
                options = options.refined(refine, ring)
        except ValueError as exc:
            raise usage_error(exc, CLI_NAMES) from None
    elif nodes is not None or perturbation or contact:
        raise click.UsageError("--nodes, --perturbation and --contact apply to the full-ring model: add --model der")
    elif refine is not None:
        from ..rod import RodOptions

        base = RodOptions()
        options = RodOptions(max_step_length=base.max_step_length / refine,
                             max_step_turning=base.max_step_turning / refine)
    require_applicable(ring, model, options, loading)
    _check_fold(ring, section, model, options)
    from ..provenance import fold_inputs, result_provenance
    from ..specs import design_label

    out_dir, replaced = choose_output_folder(out_dir, f"{design_label(ring)}-{model.value}",
                                             fold_inputs(ring, section, material, model))
    prepare_output_folder(out_dir)
    show_progress = not quiet and not as_json
    compiling = announce_compile(model, contact=bool(contact), quiet=not show_progress)
    if show_progress:
        click.echo(f"folding {ring.description} ...", err=True)
    t0 = time.perf_counter()
    with FractionBar(show_progress) as bar:
        result = fold_ring(ring, section, material, loading=loading, model=model, options=options, progress=bar)
    if compiling and show_progress:
        overhead = time.perf_counter() - t0 - result.wall_seconds
        click.echo(f"compiled the kernels in about {overhead:.1f} s (not part of the fold time)", err=True)
    summary = summarize(result)
    notes = _changed_values(result, nodes) + ([replaced] if replaced else [])
    if not as_json:  # with --json the notes (and extra.passes_through_itself) are in the document
        for note in notes:
            click.echo(f"note: {note}", err=True)
        if summary.extra.get("passes_through_itself"):
            click.echo(f"warning: the path passes through itself at theta = {passage_angles(summary)} rad: this "
                       "model lets strands cross, a real strip cannot (it slides round or is blocked); "
                       + ("" if model is Model.DER else "--model der ") + "--contact makes strands touch instead",
                       err=True)
    extra = {"notes": notes} if notes else {}
    extra["provenance"] = result_provenance(result)
    if model is Model.DER and options.contact is not None:
        extra["contact"] = _contact_summary(result)
    if loading.loads is not None:  # a load list's curves (the default loading's are the moment and energy)
        from ..loads import LoadCurves

        extra["load_curves"] = LoadCurves.from_result(result).to_dict()
    files = write_fold_outputs(result, summary, out_dir, figures=not no_figures and len(result.path) > 0,
                               figure_process=drawer, **extra)
    if as_json:
        click.echo(summary_to_json(summary, **extra))
    else:
        click.echo(format_summary(summary, out_dir=out_dir, files=list(files)))
        if "contact" in extra:
            c = extra["contact"]
            gap = "no strands ever in reach" if c["min_gap"] is None else \
                f"smallest gap {c['min_gap']:+.3f} of the contact distance (0: touching)"
            click.echo(f"  contact           {gap}; up to {c['max_pairs']} pairs, {c['touching_pairs_at_end']} "
                       "touching at the end")
        if loading.loads is not None:
            _echo_load_curves(extra["load_curves"])
        if show_progress:
            click.echo(f"total time (with analysis and figures) {time.perf_counter() - t0:.2f} s", err=True)
    if not result.status.ok:
        sys.exit(1)


def _echo_load_curves(curves: dict) -> None:
    """One line per load: its largest reaction on the path and its last one (normalized)."""
    import numpy as np

    from ..loads import load_description, parse_load

    energy = curves["energy_bar"]
    for ld, reaction in zip(curves["loads"], curves["reaction_bar"]):
        text = load_description(parse_load(_load_text(ld)))
        r = np.asarray(reaction, dtype=float)
        unit = "M R0/GJ" if ld["kind"] == "rotation" else "F R0^2/GJ"
        if r.size:
            click.echo(f"  load              {text}: reaction up to {r[np.argmax(np.abs(r))]:+.4g} {unit}, "
                       f"{r[-1]:+.4g} at the end")
    if energy:
        click.echo(f"  energy            U_bar = {energy[-1]:.6g} at lambda = {curves['parameter'][-1]:.6g} "
                   f"(largest {max(energy):.6g})")


def _load_text(ld: dict) -> str:
    if ld["kind"] == "rotation":
        return f"rotation:s={ld['s_over_length']!r},sense={ld['sense']},rate={ld['rate_rad']!r}"
    d = ",".join(repr(c) for c in ld["direction"])
    across = ",across=free" if ld.get("free_across") else ""
    return f"displacement:s={ld['s_over_length']!r},direction={d},amount={ld['amount_R0']!r}{across}"


def _loading(load_texts, load_end):
    """The :class:`~ringfold.results.Loading` of ``--load`` and ``--load-end`` (usage errors say what is allowed)."""
    from ..loads import parse_load
    from ..results import Loading

    if not load_texts:
        if load_end is not None:
            raise click.UsageError("--load-end sets the end of the load parameter of --load: add --load")
        return Loading()
    try:
        loads = tuple(parse_load(text) for text in load_texts)
        return Loading(1.0 if load_end is None else load_end, loads=loads)
    except ValueError as exc:
        message = str(exc).replace("load parameter end value", "--load-end")
        raise click.UsageError(f"--load: {message}" if "--load-end" not in message else message) from None


def _check_fold(ring, section, model, options) -> None:
    """Refuse folds the models cannot do well or in reasonable time, before any work."""
    from ..fold import ProblemTooLarge, check_cost

    try:
        check_cost(ring, model, options)
    except (ProblemTooLarge, ValueError) as exc:
        raise usage_error(exc) from None


def _contact_summary(result) -> dict:
    """The contact quantities of a full-ring fold with contact, for the JSON summary."""
    import numpy as np

    from ..analysis import end_contacts

    d = result.model_data
    gaps = np.asarray(d.get("contact_min_gap", []), dtype=float)
    finite = gaps[np.isfinite(gaps)]
    return {"min_gap": float(finite.min()) if finite.size else None,
            "min_gap_meaning": "smallest (distance / contact distance) - 1 along the path: 0 touching, "
                               "negative would be penetration; null: no strands ever in reach",
            "max_pairs": int(np.max(d.get("contact_pairs", [0]))),
            "touching_pairs_at_end": int(len(d.get("contact_end_pairs", []))),
            "touching_at_end": [{"s_over_length": list(c.s), "gap": c.gap, "stacked": c.stacked,
                                 "on_top": c.on_top} for c in end_contacts(result)],
            "touching_at_end_meaning": "the strands' arc positions from corner A over the ring length; gap: distance "
                                       "over contact distance minus 1; stacked: lying on each other (along h); "
                                       "on_top: which of the two lies higher along the folded plane's normal "
                                       "(null: side by side)",
            "renumberings": int(d.get("contact_renumberings", 0))}


def _changed_values(result, nodes) -> list[str]:
    """What the model changed of the values asked for (reported, never silent)."""
    notes = []
    if nodes is not None and result.model_data.get("nodes", nodes) != nodes:
        notes.append(f"--nodes {nodes}: the full-ring mesh needs {result.model_data['nodes']} nodes (a node at every "
                     "joint and at most 0.15 rad of natural turning per edge in the corners); used "
                     f"{result.model_data['nodes']}")
    return notes


@click.command("range")
@click.option("--polygon", "sides", type=int, default=6, help="Number of sides n.")
@click.option("--size", type=click.Choice([s.value for s in SizeConvention]), default="source")
def range_(sides, size):
    """Print the admissible side-curvature range of a regular n-gon."""
    from ..geometry import admissible_curvature_range

    try:
        lo, hi = admissible_curvature_range(sides, SizeConvention(size))
    except ValueError as exc:
        raise usage_error(exc) from None
    click.echo(f"{sides}-gon, size convention '{size}': c in {format_range(lo, hi, 6)}")


@click.command()
@click.option("--size", type=click.Choice([s.value for s in SizeConvention]), default="source")
@click.option("--json", "as_json", is_flag=True, help="Print the checks as JSON on stdout (nothing else).")
def validate(size, as_json):
    """Check the source study's single-layer cases against the reference values.

    Exact references (the circle's three-covered state, the force-free folded energy
    8 pi^2 alpha R0 / L_ring, zero moment at pi) are checked within tolerances a little
    above the rod model's discretization error; the source study's 3D finite-element
    shapes by their loops and straight sides; its packing ratios are shown with the
    reason they differ. Exits with status 1 when a check fails.
    """
    import json

    from ..io import json_ready
    from ..provenance import provenance
    from ..studies.validation import format_table, validation_rows, validation_summary

    rows = validation_rows(SizeConvention(size))
    summary = validation_summary(rows)
    if as_json:
        doc = {"summary": summary, "rows": [r.to_dict() for r in rows],
               "provenance": provenance({"size": size, "model": "rod"})}
        click.echo(json.dumps(json_ready(doc), indent=2))
    else:
        click.echo(format_table(rows))
    if not summary["ok"]:
        sys.exit(1)
