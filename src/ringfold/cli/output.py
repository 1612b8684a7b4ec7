"""What the commands print and write: progress bars, the fold summary, the fold's files.

Contract: presentation only. :class:`FractionBar` shows the progress of one fold
(fraction of ``theta_end``), :func:`count_bar` the progress of many (designs, folds,
reports); both are silent when asked to be. :func:`format_summary` is the text summary
of one fold that every folding command prints; :func:`write_fold_outputs` writes the
files every folding command writes (``curves.csv``, ``summary.json``, figures).
Progress goes to stderr; results to stdout.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path

import click

from ..limits import format_range

__all__ = ["DEFAULT_ROOT", "FractionBar", "JournalProgress", "NullBar", "backend_from_options", "choose_output_folder",
           "count_bar", "format_summary", "prepare_output_file", "prepare_output_folder", "write_fold_outputs"]

#: The parent of every command's default output: ``ringfold-out/<design label>-<what>/``
#: for one design (fold, fe run, compare, states, branches), ``ringfold-out/studies/NAME``,
#: ``ringfold-out/export``, ``ringfold-out/sweep.nc``, ``ringfold-out/atlas-<n>gon.nc``.
DEFAULT_ROOT = Path("ringfold-out")

#: The JSON documents whose ``provenance.inputs`` say which design a folder holds.
_RECORDS = ("summary.json", "comparison.json", "states.json", "branches.json")

#: The inputs that make a design (the rest, a model's mesh or options, only its accuracy).
_DESIGN_KEYS = ("ring_type", "ring_parameters", "thickness_m", "height_m", "youngs_modulus_Pa", "poisson_ratio",
                "shear_modulus_Pa", "model")


def _design(inputs: dict) -> dict:
    return {k: inputs.get(k) for k in _DESIGN_KEYS}


def recorded_design(folder: Path) -> tuple[dict | None, str | None]:
    """``(design, ring description)`` recorded in a folder's outputs, or ``(None, None)``."""
    import json

    for name in _RECORDS:
        try:
            inputs = json.loads((folder / name).read_text())["provenance"]["inputs"]
            return _design(inputs), inputs.get("ring")
        except (OSError, ValueError, KeyError, TypeError):
            continue
    return None, None


def choose_output_folder(out_dir: Path | None, name: str, inputs: dict) -> tuple[Path, str | None]:
    """The folder one design's outputs go to, and a note when it replaces another design's.

    Without ``--out`` (``out_dir`` None): ``ringfold-out/<name>/``, or ``<name>-2``, ``-3``...
    when that holds a different design (by the inputs recorded in its JSON outputs): a
    default folder never replaces another design's files. With ``--out``: that folder; when
    it holds a different design, the note says whose files are replaced.
    """
    mine = _design(inputs)
    if out_dir is not None:
        theirs, ring = recorded_design(out_dir)
        if theirs is not None and theirs != mine:
            return out_dir, f"{out_dir} held the outputs of another design ({ring}); they are replaced"
        return out_dir, None
    k = 1
    while True:
        folder = DEFAULT_ROOT / (name if k == 1 else f"{name}-{k}")
        theirs, _ = recorded_design(folder)
        if theirs is None and not any((folder / r).exists() for r in _RECORDS) or theirs == mine:
            return folder, None
        k += 1


def prepare_output_folder(path: Path, option: str = "--out") -> Path:
    """Create ``path`` (with its parents) and check that files can be written there.

    Called before any computation, so that an unusable folder (under a file, read-only,
    an empty name, a full disk) is an error at once, not after minutes of folding.
    """
    if str(path).strip() == "":
        raise click.UsageError(f"{option} '' is not allowed: give a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
        if not path.is_dir():
            raise NotADirectoryError(f"{path} is not a folder")
        import tempfile

        with tempfile.NamedTemporaryFile(dir=path, prefix=".ringfold-write-test-"):
            pass
    except OSError as exc:
        raise click.UsageError(f"{option} {path} is not a writable folder: {exc.strerror or exc}") from None
    return path


def prepare_output_file(path: Path, option: str = "--out") -> Path:
    """Check that a file can be written at ``path`` (its folder is created if missing)."""
    if str(path).strip() == "" or path.name == "":
        raise click.UsageError(f"{option} {str(path)!r} is not allowed: give a file name")
    if path.is_dir():
        raise click.UsageError(f"{option} {path} is a folder; give a file name")
    prepare_output_folder(path.parent if str(path.parent) else Path("."), option)
    return path


class NullBar:
    """A progress bar that shows nothing (``--quiet``, ``--json``)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def update(self, n, current_item=None):
        pass


def exit_interrupted(message: str):
    """Print ``message`` on stderr and end the process at once with status 130 (Ctrl-C).

    By then the worker pool has been stopped and every finished result is on disk. A
    worker stopped while it was sending a result can leave the process pool's manager
    thread waiting for the rest of that message, which the interpreter's normal exit
    would join forever; so the process ends without its exit handlers (the kernel
    releases its file locks with it).
    """
    click.echo(message, err=True)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(130)


def count_bar(show: bool, length: int, label: str, *, item: bool = False, eta: bool = True):
    """A click progress bar over ``length`` items on stderr, or a :class:`NullBar`."""
    if not show or length == 0:
        return NullBar()
    kwargs = {"item_show_func": lambda it: it or ""} if item else {}
    return click.progressbar(length=length, label=label, file=sys.stderr, show_eta=eta, show_pos=True, **kwargs)


def backend_from_options(serial: bool, scheduler: str | None):
    """``(Backend, scheduler address)`` from ``--serial`` and ``--scheduler`` (checked)."""
    from ..sweep.runner import Backend

    if serial and scheduler:
        raise click.UsageError("choose one of --serial and --scheduler")
    if scheduler is not None:
        from ..sweep.backend import check_address

        try:
            scheduler = check_address(scheduler)
        except ValueError as exc:
            raise click.UsageError(f"--scheduler: {exc}") from None
    return (Backend.SERIAL if serial else Backend.SCHEDULER if scheduler else Backend.LOCAL), scheduler


class JournalProgress:
    """``on_start`` and ``progress`` callbacks of a journaled run, shown as a count bar on stderr.

    ``describe(todo, reused)`` is the line printed when the run starts; ``unit`` names
    what is counted. Silent when ``show`` is false. Use as a context manager (the bar
    closes even when the run is interrupted).
    """

    def __init__(self, show: bool, unit: str, describe):
        self.show, self.unit, self.describe = show, unit, describe
        self.bar = None

    def on_start(self, todo: int, reused: int) -> None:
        if self.show:
            click.echo(self.describe(todo, reused), err=True)
            if todo:
                self.bar = count_bar(True, todo, self.unit)
                self.bar.__enter__()

    def progress(self, done: int, total: int) -> None:
        if self.bar is not None:
            self.bar.update(1)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self.bar is not None:
            self.bar.__exit__(None, None, None)
        return False


class FractionBar:
    """A progress bar over the fraction of ``theta_end`` reached, callable as a fold's ``progress``."""

    def __init__(self, show: bool, label: str = "theta 0 -> pi", *, eta: bool = False):
        self.bar = click.progressbar(length=1000, label=label, file=sys.stderr, show_eta=eta) if show else None
        self.done = 0

    def __enter__(self):
        if self.bar is not None:
            self.bar.__enter__()
        return self

    def __exit__(self, *exc):
        if self.bar is not None:
            self.bar.__exit__(*exc)
        return False

    def __call__(self, fraction: float) -> None:
        n = int(1000 * fraction)
        if self.bar is not None and n > self.done:
            self.bar.update(n - self.done)
            self.done = n


def _value(summary, name: str, spec: str, unit: str = "") -> str:
    """``name`` of the summary formatted with ``spec``, or "none (why)" when it is null."""
    value = getattr(summary, name)
    if value is None:
        return f"none ({summary.null_reasons.get(name, 'not computed')})"
    return f"{format(value, spec)}{unit}"


def _yes_no(summary, name: str) -> str:
    value = getattr(summary, name)
    return "unknown" if value is None else ("yes" if value else "no")


def passage_angles(summary) -> str:
    """The bending angles (rad) where the path passes through itself, "" if nowhere."""
    places = summary.extra.get("passages") or ()
    return ", ".join(sorted({f"{p['theta']:.2f}" for p in places}, key=float))


def _passages_note(summary) -> str:
    angles = passage_angles(summary)
    return f", passing through itself at theta = {angles} rad" if angles else ""


def format_summary(summary, *, title: str = "ringfold", model_line: str | None = None,
                   path_line: str | None = None, extra_lines: Sequence[str] = (), out_dir: Path | None = None,
                   files: Sequence[str] = ()) -> str:
    """The text summary of one fold (:class:`~ringfold.analysis.FoldSummary`).

    ``model_line`` and ``path_line`` replace the generic descriptions of the model and of
    the path (a model with more to say, like the finite elements); ``extra_lines`` are
    added before the timing. A quantity the path does not support is printed as "none"
    with the reason.
    """
    s = summary
    model = model_line or s.extra.get("model_description", s.model)
    residual = "none" if s.max_residual is None else f"{s.max_residual:.1e}"
    frame = "none" if s.max_frame_error is None else f"{s.max_frame_error:.1e}"
    path = path_line or f"{s.path_points} points, max residual {residual}, max frame error {frame}"
    if s.peak_moment is None:
        snap = _value(s, "peak_moment", ".4f")
    else:
        snap = (f"M_bar = {s.peak_moment:.4f} at theta = {s.theta_at_peak:.4f} rad "
                f"({math.degrees(s.theta_at_peak):.1f} deg)")
    energy = "none" if s.energy_at_pi is None else f"U_bar = {s.energy_at_pi:.5f}"
    if s.loops is None:
        shape = _value(s, "loops", "d")
    else:
        shape = (f"{s.loops} loop(s), straight sides: {_yes_no(s, 'straight_sides')}, "
                 f"self-intersecting: {_yes_no(s, 'self_intersecting')}")
    packing = ("none" if s.packing_ratio is None else f"{100.0 * s.packing_ratio:.2f} % of the deployed area")
    lines = [
        f"{title}: {s.description}",
        f"  status            {s.status} ({s.message})",
        f"  model             {model} (alpha = {s.alpha:.4f}, beta = {s.beta:.3f})",
        f"  path              {path}",
        f"  snapping point    {snap}",
        f"  energy at pi      {energy} (force-free folded state: {_value(s, 'energy_at_pi_force_free', '.5f')})",
        f"  zero crossings    {', '.join(f'{t:.4f}' for t in s.zero_crossings) or 'none'} rad",
        f"  stable states     {', '.join(f'{t:.4f}' for t in s.stable_states)} rad"
        f"{'  (bistable)' if s.bistable else ''}",
        f"  saddle energy     {_value(s, 'saddle_energy', '.4f')}"
        + ("" if s.saddle_energy is None else " (U_bar of the unstable unloaded equilibrium between the stable states)"),
        f"  barrier to fold   {_value(s, 'barrier_to_fold', '.4f')}"
        + ("" if s.barrier_to_fold is None else " (saddle minus the deployed ring's U_bar)"),
        f"  barrier to unfold {_value(s, 'barrier_to_unfold', '.4f')}"
        + ("" if s.barrier_to_unfold is None else " (saddle minus the folded state's U_bar)"),
        f"  classification    {s.state.value}" + (f" ({s.extra['state_reason']})" if s.extra.get("state_reason")
                                                   else "") + _passages_note(s),
        f"  folded shape      {shape}",
        f"  packing ratio     {packing}",
    ]
    if s.admissible_curvature:
        lo, hi = s.admissible_curvature
        lines.append(f"  admissible c      {format_range(lo, hi)}")
    lines += list(extra_lines)
    lines.append(f"  fold time         {1e3 * s.wall_seconds:.1f} ms")
    if out_dir is not None:
        lines.append(f"  written to        {out_dir}/ ({', '.join(sorted(files))})")
    return "\n".join(lines)


def write_fold_outputs(result, summary, out_dir: Path, *, figures: bool = True, figure_process=None,
                       **extra) -> dict[str, Path]:
    """Write ``curves.csv``, ``summary.json`` (with ``extra`` keys) and the figures; ``{name: path}``.

    The summary carries the fold's provenance block (inputs, versions, time, command
    line) unless ``extra`` brings its own. ``figure_process``: a started
    :class:`~ringfold.cli.figures.FigureProcess` draws the figures (the same files; if it
    fails they are drawn here).
    """
    from ..io import write_curves_csv, write_summary_json
    from ..provenance import result_provenance

    extra.setdefault("provenance", result_provenance(result))
    out_dir.mkdir(parents=True, exist_ok=True)
    files = {"curves.csv": write_curves_csv(result, out_dir / "curves.csv"),
             "summary.json": write_summary_json(summary, out_dir / "summary.json", **extra)}
    if figures:
        drawn = None
        if figure_process is not None:
            from ..analysis import folded_shape

            with contextlib.suppress(RuntimeError):  # it failed: drawn here below
                # the shape costs milliseconds here; the figure process would first load its pair search
                drawn = figure_process.draw(result, out_dir, folded_shape(result))
        if drawn is None:
            from ..plotting import save_figures

            drawn = save_figures(result, out_dir, processes=2)
        for path in drawn.values():
            files[path.name] = path
    return files


def announce_compile(model, contact: bool = False, quiet: bool = False) -> bool:
    """Say on stderr that the coming work compiles the numerical kernels (first run); whether it will."""
    from ..kernels import compile_notice

    notice = compile_notice(model, contact=contact)
    if notice and not quiet:
        click.echo(notice, err=True)
    return notice is not None
