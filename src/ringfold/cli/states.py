"""``ringfold states``, ``ringfold branches`` and ``ringfold atlas``: thin layers over :mod:`ringfold.states`.

Contract: the same ring options, units (mm, GPa), output conventions and errors as
``ringfold fold``: ``--json`` prints only a JSON document on stdout, progress goes to
stderr, bad input exits with status 2 naming the value and what is allowed.
``states`` writes ``states.json`` and the gallery and levels figures, ``branches``
``branches.json`` and the diagram, ``atlas`` a NetCDF store (journaled, resumable) with
its JSON twin and the stability map.
"""

from __future__ import annotations

import json
import math
import sys
import time

import click

from .build import build_specs, given_options, usage_error
from .options import OUTPUT_FILE, OUTPUT_FOLDER, pop_ring_values, ring_family_options
from .output import (DEFAULT_ROOT, JournalProgress, backend_from_options, choose_output_folder, prepare_output_file,
                     prepare_output_folder)

__all__ = ["atlas", "branches", "states"]

_MODELS = click.Choice(["rod", "der", "both"])


def _models(ring, choice: str | None):
    """The models a catalog uses: those that apply (default) or the one asked for."""
    from ..fold import ModelNotApplicable, applicable_models, check_applicable
    from ..results import Model

    if choice in (None, "both"):
        models = applicable_models(ring)
        if choice == "both" and Model.ROD not in models:
            raise click.UsageError(f"--model both: the rod model needs two mirror axes, which {ring.description} "
                                   "does not have; use --model der")
        return tuple(m for m in models if m in (Model.ROD, Model.DER))
    model = Model(choice)
    try:
        check_applicable(ring, model)
    except ModelNotApplicable as exc:
        raise click.UsageError(exc.advice("use --model der")) from None
    return (model,)


def _format_catalog(catalog) -> str:
    lines = [f"states of the {catalog.ring.description}: {len(catalog.stable)} stable of {len(catalog.states)} "
             f"({catalog.seconds:.1f} s)",
             f"  {'#':>2}  {'shape':<11} {'stability':<10} {'U_bar':>9}  {'lowest eigenvalues':<20} {'models':<8} "
             "strip"]
    for k, s in enumerate(catalog.states):
        shape = "non-planar" if s.loops is None else f"{s.loops} loop" + ("" if s.loops == 1 else "s")
        eig = " ".join(f"{v:.3g}" for v in s.lowest_eigenvalues[:2]) or "-"
        models = "+".join(m.value for m, _ in s.model_energies)
        strip = "passes through itself" if s.planar and s.shape.self_intersecting else ""
        lines.append(f"  {k:>2}  {shape:<11} {s.stability.value:<10} {s.energy_bar:9.4f}  {eig:<20} {models:<8} {strip}")
    for b in catalog.barriers:
        lines.append(f"  barrier {b.start} -> {b.end}: {b.height:.4g} (peak U_bar = {b.peak:.4f}, branch {b.branch})")
    lines += [f"  note: {n}" for n in catalog.notes]
    return "\n".join(lines)


@click.command()
@ring_family_options
@click.option("--model", type=_MODELS, default=None,
              help="Which models search: rod (symmetric rings), der (full ring), both (default: those that apply).")
@click.option("--max-loops", type=click.IntRange(1, 9), default=5, show_default=True,
              help="Largest loop count of the full-ring model's seeds.")
@click.option("--out", "out_dir", type=OUTPUT_FOLDER, default=None,
              help="Folder for states.json and the figures [default: ringfold-out/<ring>-states/; a default folder "
                   "never replaces another design's files].")
@click.option("--json", "as_json", is_flag=True, help="Print the catalog as JSON on stdout (nothing else).")
@click.option("--no-figures", is_flag=True, help="Skip the figures.")
@click.option("--quiet", "-q", is_flag=True, help="No progress messages.")
def states(model, max_loops, out_dir, as_json, no_figures, quiet, **ring_options):
    """Every state of the unloaded ring: energies, stability, loops, barriers.

    Example: ringfold states --polygon 6 --curvature 3
    """
    ring, section, material = build_specs(pop_ring_values(ring_options), given_options())
    models = _models(ring, model)
    from ..provenance import fold_inputs, provenance
    from ..specs import design_label

    inputs = fold_inputs(ring, section, material, "states")
    inputs.update(models=[m.value for m in models], max_loops=max_loops)
    out_dir, replaced = choose_output_folder(out_dir, f"{design_label(ring)}-states", inputs)
    prepare_output_folder(out_dir)
    if replaced and not as_json:
        click.echo(f"note: {replaced}", err=True)
    from ..files import write_text_atomic
    from ..states.catalog import state_catalog

    if not quiet and not as_json:
        click.echo(f"searching the states of {ring.description} ({', '.join(m.value for m in models)}) ...", err=True)
    catalog = state_catalog(ring, section, material, models=models, max_loops=max_loops)
    doc = {**catalog.to_dict(), "provenance": provenance(inputs)}
    write_text_atomic(out_dir / "states.json", json.dumps(doc, indent=1) + "\n")
    files = [out_dir / "states.json"]
    if not no_figures and catalog.states:
        from ..plotting.states import plot_levels, plot_state_gallery
        from ..plotting.style import save_figure

        files.append(save_figure(plot_state_gallery(catalog), out_dir / "states.png"))
        files.append(save_figure(plot_levels(catalog), out_dir / "levels.png"))
    if as_json:
        click.echo(json.dumps(doc, indent=1))
        return
    click.echo(_format_catalog(catalog))
    click.echo("files: " + ", ".join(str(f) for f in files))


@click.command()
@ring_family_options
@click.option("--model", type=click.Choice(["rod", "der"]), default=None,
              help="rod: the symmetric quarter ring (symmetric branches only); der: the full ring (every branch, "
                   "symmetry-breaking ones included). Default: rod where it applies.")
@click.option("--nodes", type=click.IntRange(12, 2000), default=None,
              help="Full-ring model nodes per layer (default 120).")
@click.option("--max-branches", type=click.IntRange(1, 50), default=12, show_default=True,
              help="Most branches to follow.")
@click.option("--out", "out_dir", type=OUTPUT_FOLDER, default=None,
              help="Folder for branches.json and the diagram [default: ringfold-out/<ring>-branches/; a default "
                   "folder never replaces another design's files].")
@click.option("--json", "as_json", is_flag=True, help="Print the diagram as JSON on stdout (nothing else).")
@click.option("--no-figures", is_flag=True, help="Skip the figure.")
def branches(model, nodes, max_branches, out_dir, as_json, no_figures, **ring_options):
    """The bifurcation diagram of the folding problem in theta: branches, folds, branch points.

    Example: ringfold branches --circle
    """
    ring, section, material = build_specs(pop_ring_values(ring_options), given_options())
    from ..branching import BranchingSettings
    from ..results import Model

    chosen = _models(ring, model)[0] if model else _models(ring, None)[0]
    if nodes is not None and chosen is not Model.DER:
        raise click.UsageError("--nodes applies to the full-ring model: add --model der")
    from ..provenance import fold_inputs, provenance
    from ..specs import design_label

    inputs = fold_inputs(ring, section, material, chosen)
    inputs.update(command="branches", nodes=nodes, max_branches=max_branches)
    out_dir, replaced = choose_output_folder(out_dir, f"{design_label(ring)}-branches", inputs)
    prepare_output_folder(out_dir)
    if replaced and not as_json:
        click.echo(f"note: {replaced}", err=True)
    settings = BranchingSettings(max_branches=max_branches, max_depth=2)
    if chosen is Model.ROD:
        from ..states.rod import rod_states

        found, _, diagram, notes = rod_states(ring, section, material, branching=settings)
    else:
        from ..states.der import PATH_NODES, der_branch_states

        found, _, diagram, notes = der_branch_states(ring, section, material, nodes=nodes or PATH_NODES,
                                                      branching=settings)
    doc = _diagram_dict(diagram, found, chosen, ring)
    doc["notes"] = list(notes)
    doc["provenance"] = provenance(inputs)
    from ..files import write_text_atomic

    write_text_atomic(out_dir / "branches.json", json.dumps(doc, indent=1) + "\n")
    files = [out_dir / "branches.json"]
    if not no_figures:
        from ..plotting.states import plot_bifurcation_diagram
        from ..plotting.style import save_figure

        files.append(save_figure(plot_bifurcation_diagram(diagram, title=ring.description), out_dir / "branches.png"))
    if as_json:
        click.echo(json.dumps(doc, indent=1))
        return
    click.echo(f"bifurcation diagram of {ring.description} ({chosen.value} model): {len(diagram.branches)} "
               f"branch(es), {len(diagram.branch_points)} branch point(s), {len(diagram.folds())} fold(s) in theta")
    for b in doc["branches"]:
        origin = "the folding path" if b["origin"] is None else f"from branch point {b['origin']}"
        click.echo(f"  branch {b['id']} ({origin}): theta in [{b['theta_min']:.4f}, {b['theta_max']:.4f}], "
                   f"{b['points']} points, ends: {', '.join(b['ends'])}")
    for p in doc["branch_points"]:
        click.echo(f"  branch point {p['id']} at theta = {p['theta']:.6f}, joining branches {p['branches']}")
    for s in doc["states"]:
        click.echo(f"  unloaded state on branch {s['branch']} at theta = {s['theta']:.6f}: {s['label']}")
    click.echo("files: " + ", ".join(str(f) for f in files))


def _diagram_dict(diagram, found, model, ring) -> dict:
    from ..io import json_ready

    return json_ready({
        "ring": ring.description, "model": model.value, "status": diagram.status.value, "message": diagram.message,
        "branches": [{"id": b.id, "origin": b.origin, "depth": b.depth, "points": len(b.path),
                      "theta_min": float(b.path.lam.min()), "theta_max": float(b.path.lam.max()),
                      "ends": [e.value for e in b.ends],
                      "folds": [float(p.lam) for p in b.folds],
                      "theta": b.path.lam, "moment_bar": b.path.observables[:, 0],
                      "energy_bar": b.path.observables[:, 1],
                      # per point: the parity of the stability index under angle control (0: as
                      # stable as the flat start; the sign changes of det R_x counted from it)
                      "stability_index_parity": b.path.stability_parity} for b in diagram.branches],
        "branch_points": [{"id": n.id, "theta": n.lam, "branches": list(n.branches), "simple": n.simple}
                          for n in diagram.branch_points],
        "states": [{"branch": s.branch, "theta": s.state.theta, "label": s.state.label,
                    "energy_bar": s.state.energy_bar, "stability": s.state.stability.value} for s in found]})


def _curvatures(text: str, sides: int, size) -> list[float]:
    """``admissible:COUNT`` (the whole admissible range, ends included), ``START:STOP:COUNT`` or values."""
    from ..geometry import admissible_curvature_range
    from ..sweep.space import parse_axis

    text = text.strip()
    if text.startswith("admissible"):
        _, _, count = text.partition(":")
        try:
            n = int(count)
        except ValueError:
            raise click.UsageError(f"--curvature {text!r}: give admissible:COUNT with an integer COUNT >= 2") from None
        if not 2 <= n <= 10_000:
            raise click.UsageError(f"--curvature {text!r}: COUNT {n} is outside the allowed range [2, 10000]")
        import numpy as np

        return [float(c) for c in np.linspace(*admissible_curvature_range(sides, size), n)]
    try:
        axis = parse_axis(text)
    except ValueError as exc:
        raise click.UsageError(f"--curvature: {exc}") from None
    if isinstance(axis, dict):
        start, stop, count = axis["linspace"]
        if not 1 <= count <= 10_000:
            raise click.UsageError(f"--curvature {text!r}: COUNT {count} is outside the allowed range [1, 10000]")
        return [start + (stop - start) * k / max(count - 1, 1) for k in range(count)]
    if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in axis):
        raise click.UsageError(f"--curvature {text!r}: give numbers, START:STOP:COUNT or admissible:COUNT")
    return [float(v) for v in axis]


@click.command()
@click.option("--polygon", "sides", type=click.IntRange(3, 64), default=6, show_default=True,
              help="Number of sides n of the regular polygon.")
@click.option("--curvature", default="admissible:101", show_default=True,
              help="Side curvatures: admissible:COUNT (the admissible range, ends included), START:STOP:COUNT, "
                   "or values -1.8,0,2.")
@click.option("--layers", type=click.IntRange(1, 2), default=1, show_default=True, help="Layers of the ring.")
@click.option("--corner-ratio", type=float, default=0.025, show_default=True, help="rc / R0.")
@click.option("--aspect", type=float, default=4.0, show_default=True, help="h / t.")
@click.option("--nu", type=float, default=0.3, show_default=True, help="Poisson's ratio.")
@click.option("--max-loops", type=click.IntRange(1, 9), default=5, show_default=True,
              help="Largest loop count of the full-ring model's seeds.")
@click.option("--out", "store", type=OUTPUT_FILE, default=None,
              help="NetCDF store (default ringfold-out/atlas-<n>gon.nc); finished curvatures are journaled in "
                   "STORE.parts/ (resume by running again).")
@click.option("--scheduler", default=None, help="Address of a running Dask scheduler (tcp://host:port).")
@click.option("--workers", type=click.IntRange(1, 64), default=2, show_default=True,
              help="Worker processes of the local Dask cluster (ignored with --scheduler).")
@click.option("--serial", is_flag=True, help="No Dask: one curvature after the other in this process.")
@click.option("--no-figures", is_flag=True, help="Skip the stability map.")
@click.option("--json", "as_json", is_flag=True, help="Print the atlas summary as JSON on stdout (nothing else).")
@click.option("--quiet", "-q", is_flag=True, help="No progress bar.")
def atlas(sides, curvature, layers, corner_ratio, aspect, nu, max_loops, store, scheduler, workers, serial,
          no_figures, as_json, quiet):
    """The stable-state atlas of a polygon family: every state against the side curvature c.

    Example: ringfold atlas --polygon 6 --curvature admissible:101
    """
    from ..geometry import SizeConvention
    from ..states.atlas import run_atlas
    from ..sweep.runner import StoreLocked
    from ..sweep.space import SweepSettings

    backend, scheduler = backend_from_options(serial, scheduler)
    for name, value, low in (("--corner-ratio", corner_ratio, 0.0), ("--aspect", aspect, 1.0)):
        if not (math.isfinite(value) and value > low):
            raise click.UsageError(f"{name} {value!r} is outside the allowed range ({low:g}, inf)")
    if not (math.isfinite(nu) and -1.0 < nu < 0.5):
        raise click.UsageError(f"--nu {nu!r} is outside the allowed range (-1, 0.5)")
    settings = SweepSettings()
    try:
        values = _curvatures(curvature, sides, SizeConvention(settings.size))
    except ValueError as exc:
        raise usage_error(exc) from None
    store = store or DEFAULT_ROOT / f"atlas-{sides}gon.nc"
    prepare_output_file(store)
    show = not quiet and not as_json
    t0 = time.perf_counter()
    watch = JournalProgress(show, "catalogs", lambda todo, reused: f"atlas: {len(values)} curvatures, {reused} "
                                                                   f"already done, {todo} catalogs to compute")
    try:
        with watch:
            result = run_atlas(sides, values, store, layers=layers, corner_ratio=corner_ratio, aspect=aspect, nu=nu,
                               settings=settings, backend=backend, scheduler=scheduler, workers=workers,
                               max_loops=max_loops, progress=watch.progress, on_start=watch.on_start)
    except KeyboardInterrupt:
        click.echo(f"\ninterrupted: finished curvatures are journaled in {store}.parts/; run the same command again "
                   "to resume", err=True)
        sys.exit(130)
    except (StoreLocked, RuntimeError) as exc:
        raise click.ClickException(str(exc)) from None
    except ValueError as exc:
        raise usage_error(exc) from None
    figure = gallery = None
    if not no_figures:
        from ..plotting.states import plot_atlas, plot_state_gallery
        from ..plotting.style import save_figure

        figure = save_figure(plot_atlas(result), store.with_name(store.stem + "-map.png"))
        counts = result.stable_counts()
        if counts:
            # the gallery of the states' shapes where the family has the most stable states
            # (a catalog again: the atlas's records keep no configurations)
            from ..sweep.evaluate import design_specs
            from ..sweep.space import Design
            from ..states.catalog import state_catalog

            c_most = max(counts, key=lambda item: item[1])[0]
            ring, section, material, _, _ = design_specs(Design(sides=sides, layers=layers, curvature=c_most,
                                                                corner_ratio=corner_ratio, aspect=aspect, nu=nu,
                                                                model="der"), settings)
            catalog = state_catalog(ring, section, material, max_loops=max_loops)
            gallery = save_figure(plot_state_gallery(catalog), store.with_name(store.stem + "-gallery.png"))
    doc = result.to_dict()
    doc.update(store=str(store), json=str(store) + ".json", map=str(figure) if figure else None,
               gallery=str(gallery) if gallery else None, wall_seconds=time.perf_counter() - t0)
    if as_json:
        click.echo(json.dumps({k: v for k, v in doc.items() if k != "families"}, indent=1))
        return
    click.echo(f"atlas of the {result.title}: {len(values)} curvatures ({result.computed} computed in "
               f"{result.seconds:.1f} s, {result.reused} reused), {len(result.families)} state families")
    for c0, c1, n in result.count_intervals():
        click.echo(f"  c in [{c0:+.4f}, {c1:+.4f}]: {n} stable state(s)")
    for f in result.families:
        for e in f.ends:
            click.echo(f"  family {f.id} ({f.loops if f.loops is not None else 'non-planar'} loops) {e.kind} between "
                       f"c = {e.bracket[0]:+.4f} and {e.bracket[1]:+.4f}")
    for c, message in result.failed:
        click.echo(f"  c = {c:+.4f}: no catalog ({message})")
    click.echo(f"store: {store}\njson:  {store}.json" + (f"\nmap:   {figure}" if figure else "")
               + (f"\ngallery: {gallery}" if gallery else ""))
