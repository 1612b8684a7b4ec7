"""Study reports: one self-contained HTML file per study, the same table as CSV and Markdown.

Contract: read a :class:`~ringfold.studies.StudyRun` whose folds were already computed
and write, into the study's output folder,

- ``figures/*.png``: the study figures of :mod:`ringfold.study_plots` (shape grid,
  moment and energy curves, packing ratio, 3D snapshots);
- ``animations/<case>.gif``: one animation per ring (its primary model);
- ``table.csv``, ``table.md``: one row per ring, every model's values, the differences
  between the models and the source study's reported values (SPEC 6) where it gives one;
- ``summaries.json``: the full :class:`~ringfold.analysis.FoldSummary` of every fold;
- ``report.html``: all of it in one file that works offline: figures and animations
  embedded as base64 data, plotly.js inlined, and an interactive 3D view of every fold
  with a ``theta`` slider.

The expensive artefacts (figures, animations) are independent render tasks that can run
in worker processes (:func:`write_reports`); the HTML is assembled from their files.
Nothing here folds a ring: reports read stored results only.
"""

from __future__ import annotations

import base64
import concurrent.futures
import csv
import datetime
import html
import json
import math
import multiprocessing
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from . import analysis
from .analysis import FoldSummary
from .io import load_result, summary_to_json
from .results import FoldResult, Model
from .studies import JobSource, Study, StudyRun

__all__ = [
    "Column",
    "ReportFiles",
    "interactive_view_data",
    "study_table",
    "table_columns",
    "table_markdown",
    "write_report",
    "write_reports",
    "write_table_csv",
    "write_table_markdown",
]

#: PNG resolution of the study figures.
FIGURE_DPI = 150

#: Path points per fold in the interactive 3D view (the slider's stops).
VIEW_FRAMES = 49

#: Frames of each animation.
ANIMATION_FRAMES = 36

FIGURES = {
    "shapes": "Deployed (top) and folded (bottom) shapes per curvature. Folded rings are drawn in their own plane, "
              "the plane the packing ratio is measured in; where both models apply, rod (solid) and full-ring "
              "(dashed) overlay.",
    "curves": "(a) Moment and (b) strain energy against the bending angle, one colour per ring; rod model solid, "
              "full-ring model dashed.",
    "packing": "Packing ratio of the folded ring against the side curvature; numbers give the loops of the folded "
               "state; stars: the source study's 3D finite-element values (SPEC 6).",
    "snapshots": "Folding path in isometric 3D at theta = 0, pi/4, pi/2, 3pi/4, pi (A, B: loading points).",
}

_MODEL_NAMES = {Model.ROD: "rod", Model.DER: "full ring", Model.FE: "FE"}


# --- the table ---------------------------------------------------------------------------

@dataclass(frozen=True)
class Column:
    """One column of the study table: row key, header, and how to print a value."""

    key: str
    header: str
    kind: str  # "text", "float", "percent", "int", "bool", "diff", "diff_percent", "relative"
    digits: int = 4

    def format(self, value) -> str:
        """Human-readable text (HTML and Markdown); "–" for a missing value."""
        if value is None or (isinstance(value, float) and math.isnan(value)):
            return "–"
        if self.kind == "text":
            return str(value)
        if self.kind == "bool":
            return "yes" if value else "no"
        if self.kind == "int":
            return str(int(value))
        if self.kind == "percent":
            return f"{100.0 * value:.2f} %"
        if self.kind == "diff":
            return f"{value:+.3g}"
        if self.kind == "diff_percent":
            return f"{100.0 * value:+.2f} pt"
        if self.kind == "relative":
            return f"{100.0 * value:+.2f} %"
        return f"{value:.{self.digits}f}"

    def csv(self, value) -> str:
        """Machine-readable text: full precision, booleans ``true``/``false``, missing empty."""
        if value is None or (isinstance(value, float) and math.isnan(value)):
            return ""
        if isinstance(value, bool):
            return "true" if value else "false"
        if isinstance(value, float):
            return f"{value:.10g}"
        return str(value)


_PER_MODEL = (
    ("peak_moment", "peak M̄", "float"),
    ("theta_at_peak", "θ at peak", "float"),
    ("energy_at_pi", "Ū(π)", "float"),
    ("packing_ratio", "packing", "percent"),
    ("loops", "loops", "int"),
    ("straight_sides", "straight sides", "bool"),
    ("state", "classification", "text"),
    ("stable_at_pi", "stable at π", "bool"),
    ("status", "status", "text"),
    ("fold_seconds", "fold time (s)", "float"),
)

_REPORTED = (
    ("packing_ratio", "packing", "percent"),
    ("loops", "loops", "int"),
    ("straight_sides", "straight sides", "bool"),
)


def table_columns(study: Study) -> list[Column]:
    """The study table's columns: the ring, every model's values, differences, references."""
    cols = [Column("case", "ring", "text"), Column("curvature", "c (run)", "float", 4),
            Column("layers", "layers", "int"),
            Column("energy_at_pi_exact", "Ū(π) force-free (exact)", "float")]
    for m in study.models:
        name = _MODEL_NAMES[m]
        for key, header, kind in _PER_MODEL:
            if key == "stable_at_pi" and m is not Model.DER:
                continue  # only the full-ring model computes Hessian eigenvalues
            cols.append(Column(f"{m.value}_{key}", f"{header} ({name})", kind, 2 if key == "fold_seconds" else 4))
    if Model.ROD in study.models and Model.DER in study.models:
        cols += [Column("diff_peak_moment", "Δ peak M̄ (full ring − rod)", "diff"),
                 Column("rel_diff_peak_moment", "Δ peak M̄ relative", "relative"),
                 Column("diff_theta_at_peak", "Δ θ at peak", "diff"),
                 Column("diff_energy_at_pi", "Δ Ū(π)", "diff"),
                 Column("rel_diff_energy_at_pi", "Δ Ū(π) relative", "relative"),
                 Column("diff_packing_ratio", "Δ packing", "diff_percent"),
                 Column("models_agree", "same loops and class", "bool")]
    reported = {k for c in study.cases for k in c.reported}
    for key, header, kind in _REPORTED:
        if key in reported:
            cols.append(Column(f"reported_{key}", f"{header} (source study, 3D FE)", kind))
    cols.append(Column("note", "note", "text"))
    return cols


def _stable_at_pi(result: FoldResult) -> bool | None:
    """Whether the last path point is stable (lowest Hessian eigenvalue > 0), if known."""
    eig = result.path.lowest_eigenvalue
    if eig is None or len(eig) == 0 or not np.isfinite(eig[-1]):
        return None
    return bool(eig[-1] > 0.0)


def _summaries(run: StudyRun) -> dict[tuple[str, Model], FoldSummary]:
    out = {}
    for o in run.outcomes:
        if o.result is not None and len(o.result.path):
            out[(o.job.case, o.job.model)] = analysis.summarize(o.result)
    return out


def study_table(run: StudyRun, summaries: dict | None = None) -> list[dict]:
    """One row per ring: raw values by :func:`table_columns` key (None where missing)."""
    summaries = _summaries(run) if summaries is None else summaries
    rows = []
    for case in run.study.cases:
        row: dict = {"case": case.label, "curvature": case.curvature, "layers": case.ring.layers,
                     "note": case.note or None}
        exact = None
        for m in run.study.models:
            s = summaries.get((case.label, m)) if m in case.models else None
            o = run.outcome(case.label, m)
            if s is not None:
                exact = s.energy_at_pi_force_free
            for key, _, _ in _PER_MODEL:
                if key == "stable_at_pi":
                    value = _stable_at_pi(o.result) if (o is not None and o.result is not None) else None
                elif key == "fold_seconds":
                    value = o.result.wall_seconds if (o is not None and o.result is not None) else None
                elif key == "status":
                    value = (s.status if s is not None else
                             ("failed: " + o.error if o is not None and o.source is JobSource.FAILED else None))
                elif s is None:
                    value = None
                else:
                    value = getattr(s, key)
                    value = value.value if hasattr(value, "value") else value
                row[f"{m.value}_{key}"] = value
        row["energy_at_pi_exact"] = exact
        rod, der = summaries.get((case.label, Model.ROD)), summaries.get((case.label, Model.DER))
        for key in ("peak_moment", "theta_at_peak", "energy_at_pi", "packing_ratio"):
            d = (getattr(der, key) - getattr(rod, key)) if rod is not None and der is not None else None
            row[f"diff_{key}"] = d
            if key in ("peak_moment", "energy_at_pi"):
                ref = getattr(rod, key) if rod is not None else None
                row[f"rel_diff_{key}"] = d / ref if d is not None and ref not in (None, 0.0) else None
        row["models_agree"] = (rod.loops == der.loops and rod.state == der.state) if rod and der else None
        for key, _, _ in _REPORTED:
            row[f"reported_{key}"] = case.reported.get(key)
        rows.append(row)
    return rows


def write_table_csv(run: StudyRun, path: str | Path, rows: list[dict] | None = None) -> Path:
    """The study table as CSV (header: column keys; full precision)."""
    path = Path(path)
    rows = study_table(run) if rows is None else rows
    cols = table_columns(run.study)
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([c.key for c in cols])
        for row in rows:
            w.writerow([c.csv(row.get(c.key)) for c in cols])
    return path


def table_markdown(run: StudyRun, rows: list[dict] | None = None) -> str:
    """The study table as a Markdown (pipe) table."""
    rows = study_table(run) if rows is None else rows
    cols = table_columns(run.study)

    def cell(text: str) -> str:
        return text.replace("|", "\\|").replace("\n", " ")

    lines = ["| " + " | ".join(cell(c.header) for c in cols) + " |",
             "| " + " | ".join("---" if c.kind == "text" else "---:" for c in cols) + " |"]
    lines += ["| " + " | ".join(cell(c.format(row.get(c.key))) for c in cols) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def write_table_markdown(run: StudyRun, path: str | Path, rows: list[dict] | None = None) -> Path:
    path = Path(path)
    text = f"# {run.study.title}\n\n" + "\n".join(f"- {line}" for line in _mesh_lines(run.study)) + "\n\n"
    text += table_markdown(run, rows)
    if run.study.all_notes:
        text += "\n" + "\n".join(f"- {n}" for n in run.study.all_notes) + "\n"
    path.write_text(text)
    return path


def _mesh_lines(study: Study) -> list[str]:
    lines = []
    if Model.ROD in study.models:
        from .rod import RodOptions

        o = RodOptions()
        lines.append(f"rod model: symmetric quarter ring, RK4 steps <= {o.max_step_length:g} R0 and "
                     f"<= {o.max_step_turning:g} rad of natural turning (RodOptions defaults)")
    if Model.DER in study.models:
        counts = sorted({study.options(Model.DER, c.ring).node_count(c.ring) for c in study.cases
                         if Model.DER in c.models})
        lines.append(f"full-ring model: {study.nodes_per_layer} nodes per layer (DEROptions(nodes="
                     f"{', '.join(str(n) for n in counts)})), corners refined to <= 0.15 rad of turning per edge, "
                     "lowest Hessian eigenvalues at every path point")
    s, m = study.section, study.material
    lines.append(f"section t = {1e3 * s.thickness:g} mm, h = {1e3 * s.height:g} mm; E = {m.youngs_modulus / 1e9:g} GPa, "
                 f"nu = {m.poisson_ratio:g}; folded to theta = {study.loading.theta_end:.4f} rad")
    return lines


# --- render tasks (figures, animations) ------------------------------------------------------

@dataclass(frozen=True)
class _RenderTask:
    """One expensive artefact: the study figures, or the animation of one fold."""

    kind: str                     # "figures" or "animation"
    run: StudyRun                 # results stripped when sent to a worker (reloaded from cache)
    out: Path
    case: str = ""
    model: Model | None = None
    frames: int = ANIMATION_FRAMES


def _stripped(run: StudyRun) -> StudyRun:
    return replace(run, outcomes=tuple(replace(o, result=None) for o in run.outcomes))


def _reloaded(run: StudyRun) -> StudyRun:
    outcomes = []
    for o in run.outcomes:
        if o.result is None and o.source is not JobSource.FAILED:
            o = replace(o, result=load_result(o.cache_path))
        outcomes.append(o)
    return replace(run, outcomes=tuple(outcomes))


def _figure_makers():
    from . import study_plots as sp

    return {"shapes": sp.plot_shape_grid, "curves": sp.plot_moment_energy, "packing": sp.plot_packing,
            "snapshots": sp.plot_snapshot_grid}


def _render(task: _RenderTask) -> dict[str, Path]:
    """Run one task (in a worker: results are reloaded from the cache first)."""
    from . import study_plots as sp

    run = _reloaded(task.run)
    if task.kind == "figures":
        folder = task.out / "figures"
        folder.mkdir(parents=True, exist_ok=True)
        files = {}
        for name, make in _figure_makers().items():
            fig = make(run)
            path = folder / f"{name}.png"
            fig.savefig(path, dpi=FIGURE_DPI)
            fig.clear()
            files[name] = path
        return files
    result = run.result(task.case, task.model)
    case = run.study.case(task.case)
    path = task.out / "animations" / f"{case.slug}.gif"
    sp.animate_fold(result, path, frames=task.frames,
                    title=f"{run.study.title}: {case.label} ({_MODEL_NAMES[task.model]} model)")
    return {f"animation:{task.case}": path}


def _tasks(run: StudyRun, out: Path, animations: bool, frames: int) -> list[_RenderTask]:
    from .study_plots import primary_model

    tasks = []
    if any(o.result is not None for o in run.outcomes):
        tasks.append(_RenderTask("figures", run, out))
    if animations:
        for case in run.study.cases:
            results = run.results(case.label)
            if not results:
                continue
            model = primary_model(case) if primary_model(case) in results else next(iter(results))
            if len(results[model].path) > 1:
                tasks.append(_RenderTask("animation", run, out, case.label, model, frames))
    return tasks


def _run_tasks(tasks: list[_RenderTask], workers: int, progress: Callable[[int, int, str], None] | None):
    files: dict[tuple[str, str], Path] = {}
    total = len(tasks)

    def done(k: int, task: _RenderTask, produced: dict[str, Path]) -> None:
        for name, path in produced.items():
            files[(task.run.study.name, name)] = path
        if progress is not None:
            progress(k, total, f"{task.run.study.name}: {task.kind} {task.case}".strip())

    if workers <= 1 or total <= 1:
        for k, task in enumerate(tasks, 1):
            done(k, task, _render(task))
        return files
    # longest first: figure sets, then animations of the biggest folds
    order = sorted(tasks, key=lambda t: (t.kind != "figures",))
    context = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(max_workers=min(workers, total), mp_context=context) as pool:
        futures = {pool.submit(_render, replace(t, run=_stripped(t.run))): t for t in order}
        for k, future in enumerate(concurrent.futures.as_completed(futures), 1):
            done(k, futures[future], future.result())
    return files


# --- the interactive 3D view -----------------------------------------------------------------

def interactive_view_data(case_label: str, results: dict[Model, FoldResult], frames: int = VIEW_FRAMES) -> dict:
    """Data of one interactive view: centrelines of every model at ``frames`` angles.

    The slider's stops are ``frames`` angles evenly from 0 to the largest ``theta``
    reached by the first model; each model shows its stored path point nearest to the
    angle (:meth:`FoldResult.index_at`). Coordinates in units of ``R0``, centred on the
    centreline's centroid (:func:`ringfold.study_plots.centred_points`: the models fix
    rigid translation differently), rounded to 1e-4 (0.02 mm at the default ``R0``), the
    ring closed.

    Returns
    -------
    dict
        ``{"label", "thetas", "models", "frames", "loading", "half_width"}``; ``frames[k][j]``
        is ``[x, y, z]`` (lists) of model ``j`` at stop ``k``; ``loading[k]`` the loading
        points ``A``, ``B`` of the first model.
    """
    from .study_plots import centred_points

    if not results:
        raise ValueError(f"case {case_label!r} has no fold to show")
    first = next(iter(results.values()))
    thetas = np.linspace(0.0, float(np.max(first.path.theta)), frames)
    out_frames, loading = [], []
    half = 0.0
    for theta in thetas:
        row = []
        for j, result in enumerate(results.values()):
            pts = centred_points(result, result.index_at(float(theta)))
            closed = np.vstack([pts, pts[:1]])
            half = max(half, float(np.max(np.abs(closed))))
            row.append([np.round(closed[:, c], 4).tolist() for c in range(3)])
            if j == 0:
                ab = pts[[0, len(pts) // 2]]
                loading.append([np.round(ab[:, c], 4).tolist() for c in range(3)])
        out_frames.append(row)
    return {"label": case_label, "thetas": [round(float(t), 6) for t in thetas],
            "models": [_MODEL_NAMES[m] for m in results], "frames": out_frames, "loading": loading,
            "half_width": round(1.08 * half, 4)}


_VIEW_JS = r"""
(function () {
  "use strict";
  var styles = [{color: "#1f77b4", width: 5, dash: "solid"}, {color: "#ff7f0e", width: 4, dash: "dash"}];
  function deg(t) { return Math.round(t * 180 / Math.PI); }
  function init(view, k) {
    var div = document.getElementById("view-" + k);
    var slider = document.getElementById("slider-" + k);
    var readout = document.getElementById("theta-" + k);
    var h = view.half_width;
    var traces = view.models.map(function (name, j) {
      var f = view.frames[0][j];
      return {type: "scatter3d", mode: "lines", name: name + " model", x: f[0], y: f[1], z: f[2],
              line: styles[j % styles.length], hoverinfo: "name"};
    });
    var ab = view.loading[0];
    traces.push({type: "scatter3d", mode: "markers+text", name: "loading points", x: ab[0], y: ab[1], z: ab[2],
                 text: ["A", "B"], textposition: "top center", marker: {size: 4, color: "#d62728"},
                 hoverinfo: "text"});
    var axis = function (title) {
      return {range: [-h, h], title: {text: title}, zeroline: false, showspikes: false};
    };
    var layout = {
      margin: {l: 0, r: 0, t: 10, b: 0}, showlegend: true, legend: {x: 0, y: 1},
      scene: {xaxis: axis("E1 / R0"), yaxis: axis("E2 / R0"), zaxis: axis("E3 / R0"), aspectmode: "cube",
              camera: {eye: {x: 1.3, y: 1.3, z: 1.3}, projection: {type: "orthographic"}}},
      uirevision: "keep"
    };
    Plotly.newPlot(div, traces, layout, {displaylogo: false, responsive: true});
    function show(i) {
      var frame = view.frames[i];
      var upd = {x: [], y: [], z: []};
      frame.forEach(function (f) { upd.x.push(f[0]); upd.y.push(f[1]); upd.z.push(f[2]); });
      var ab = view.loading[i];
      upd.x.push(ab[0]); upd.y.push(ab[1]); upd.z.push(ab[2]);
      var idx = traces.map(function (_, j) { return j; });
      Plotly.restyle(div, upd, idx);
      readout.textContent = "θ = " + deg(view.thetas[i]) + "° (" + view.thetas[i].toFixed(3) + " rad)";
      div.setAttribute("data-frame", String(i));
    }
    slider.addEventListener("input", function () { show(parseInt(slider.value, 10)); });
    show(parseInt(slider.value, 10));
  }
  function start() {
    var views = JSON.parse(document.getElementById("ringfold-views").textContent);
    views.forEach(init);
    document.body.setAttribute("data-views-ready", String(views.length));
  }
  if (document.readyState === "loading") { document.addEventListener("DOMContentLoaded", start); } else { start(); }
})();
"""

_CSS = """
body { font-family: "DejaVu Sans", Helvetica, Arial, sans-serif; margin: 1.5em auto; max-width: 1200px;
       color: #222; line-height: 1.4; padding: 0 1em; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; } h2 { margin-top: 1.6em; border-bottom: 1px solid #ccc; }
.meta { color: #555; font-size: 0.9em; }
.table-wrap { overflow-x: auto; }
table { border-collapse: collapse; font-size: 0.8em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.45em; text-align: right; white-space: nowrap; }
th { background: #f2f2f2; } td.text { text-align: left; }
figure { margin: 1.2em 0; } figure img { max-width: 100%; height: auto; border: 1px solid #eee; }
figcaption { font-size: 0.85em; color: #444; }
.case { display: grid; grid-template-columns: minmax(300px, 1fr) minmax(320px, 1fr); gap: 1em; align-items: start; }
.view { width: 100%; height: 420px; border: 1px solid #eee; }
.slider-row { display: flex; gap: 0.8em; align-items: center; }
.slider-row input { flex: 1; }
.failed { color: #b00; }
"""


def _img(path: Path, alt: str, mime: str) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return f'<img src="data:{mime};base64,{data}" alt="{html.escape(alt)}">'


def _table_html(run: StudyRun, rows: list[dict]) -> str:
    cols = table_columns(run.study)
    head = "".join(f"<th>{html.escape(c.header)}</th>" for c in cols)
    body = []
    for row in rows:
        cells = []
        for c in cols:
            cls = ' class="text"' if c.kind == "text" else ""
            cells.append(f"<td{cls}>{html.escape(c.format(row.get(c.key)))}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return (f'<div class="table-wrap"><table id="study-table"><thead><tr>{head}</tr></thead>'
            f'<tbody>{"".join(body)}</tbody></table></div>')


def _json_for_script(data) -> str:
    # "</" would end the <script> element early
    return json.dumps(data, separators=(",", ":")).replace("</", "<\\/")


@dataclass(frozen=True)
class ReportFiles:
    """What :func:`write_report` wrote for one study."""

    html: Path
    csv: Path
    markdown: Path
    summaries: Path
    figures: dict[str, Path] = field(default_factory=dict)
    animations: dict[str, Path] = field(default_factory=dict)
    table: tuple[dict, ...] = ()  # the rows of :func:`study_table`


def _assemble(run: StudyRun, out: Path, files: dict[str, Path], interactive: bool) -> ReportFiles:
    from . import __version__

    summaries = _summaries(run)
    rows = study_table(run, summaries)
    csv_path = write_table_csv(run, out / "table.csv", rows)
    md_path = write_table_markdown(run, out / "table.md", rows)
    summaries_path = out / "summaries.json"
    # one JSON document per fold, as `ringfold fold --json` prints it (NaN -> null)
    summaries_path.write_text("[\n" + ",\n".join(summary_to_json(s, case=case, model_used=model.value)
                                                 for (case, model), s in summaries.items()) + "\n]\n")
    study = run.study
    figures = {k: v for k, v in files.items() if not k.startswith("animation:")}
    animations = {k.split(":", 1)[1]: v for k, v in files.items() if k.startswith("animation:")}
    computed, cached, failed = (run.count(s) for s in (JobSource.COMPUTED, JobSource.CACHE, JobSource.FAILED))
    fold_seconds = sum(o.result.wall_seconds for o in run.outcomes if o.result is not None)
    parts = [
        "<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>ringfold study: {html.escape(study.title)}</title>", f"<style>{_CSS}</style>",
    ]
    views = []
    if interactive:
        import plotly.offline

        parts.append(f"<script>{plotly.offline.get_plotlyjs()}</script>")
    parts += ["</head>", "<body>", f"<h1>{html.escape(study.title)}</h1>",
              f'<p class="meta">ringfold {html.escape(__version__)} study <code>{html.escape(study.name)}</code>, '
              f"{len(study.cases)} rings, {len(run.outcomes)} folds ({computed} computed in this run, {cached} "
              f"from the cache, {failed} failed; {fold_seconds:.1f} s of fold time in all). Generated "
              f"{datetime.datetime.now().astimezone().strftime('%Y-%m-%d %H:%M %Z')}.</p>",
              "<h2>Models and mesh</h2><ul>"]
    parts += [f"<li>{html.escape(line)}</li>" for line in _mesh_lines(study)]
    parts.append("</ul>")
    if study.all_notes:
        parts.append("<h2>Notes</h2><ul>" + "".join(f"<li>{html.escape(n)}</li>" for n in study.all_notes)
                     + "</ul>")
    failures = [o for o in run.outcomes if o.source is JobSource.FAILED or (o.result and not o.result.status.ok)]
    if failures:
        parts.append('<h2 class="failed">Folds that did not complete</h2><ul class="failed">')
        for o in failures:
            why = o.error if o.result is None else o.result.message
            parts.append(f"<li>{html.escape(o.job.label)}: {html.escape(why)}</li>")
        parts.append("</ul>")
    parts += ["<h2>Results</h2>",
              "<p>One row per ring. M̄ = M R0/GJ (twisting moment at a loading point), Ū = U R0/GJ (whole ring), "
              "θ in rad; "
              "packing: folded filled area over deployed area; Δ: full-ring minus rod model. Also as "
              '<a href="table.csv">table.csv</a> and <a href="table.md">table.md</a>.</p>',
              _table_html(run, rows), "<h2>Figures</h2>"]
    for name, caption in FIGURES.items():
        if name in figures:
            parts.append(f'<figure id="figure-{name}">{_img(figures[name], name, "image/png")}'
                         f"<figcaption>{html.escape(caption)}</figcaption></figure>")
    parts.append("<h2>Each fold</h2>")
    for case in study.cases:
        results = run.results(case.label)
        parts.append(f'<section class="fold"><h3>{html.escape(case.label)}</h3>'
                     f'<p class="meta">{html.escape(case.ring.description)}'
                     f"{' — ' + html.escape(case.note) if case.note else ''}</p>")
        if not results:
            parts.append('<p class="failed">no fold available</p></section>')
            continue
        parts.append('<div class="case">')
        if case.label in animations:
            parts.append(f"<figure>{_img(animations[case.label], 'animation of ' + case.label, 'image/gif')}"
                         "<figcaption>Animation (left: ring in isometric 3D; right: moment, the dot follows the "
                         f'fold). File: <a href="animations/{html.escape(animations[case.label].name)}">'
                         f"{html.escape(animations[case.label].name)}</a>.</figcaption></figure>")
        if interactive:
            k = len(views)
            views.append(interactive_view_data(case.label, results))
            parts.append(f'<div><div class="view" id="view-{k}"></div><div class="slider-row">'
                         f'<label for="slider-{k}">θ</label><input type="range" id="slider-{k}" min="0" '
                         f'max="{VIEW_FRAMES - 1}" value="0" step="1" aria-label="bending angle of {html.escape(case.label)}">'
                         f'<span id="theta-{k}">θ = 0°</span></div><p class="meta">Interactive: drag to rotate, '
                         "scroll to zoom; the slider sets the bending angle. Each ring is centred on its centroid.</p></div>")
        parts.append("</div></section>")
    if interactive:
        parts.append(f'<script type="application/json" id="ringfold-views">{_json_for_script(views)}</script>')
        parts.append(f"<script>{_VIEW_JS}</script>")
    parts += ["</body>", "</html>"]
    html_path = out / "report.html"
    html_path.write_text("\n".join(parts), encoding="utf-8")
    return ReportFiles(html_path, csv_path, md_path, summaries_path, figures, animations, tuple(rows))


def write_reports(runs: Sequence[tuple[StudyRun, str | Path]], *, workers: int = 1, animations: bool = True,
                  interactive: bool = True, animation_frames: int = ANIMATION_FRAMES,
                  progress: Callable[[int, int, str], None] | None = None) -> list[ReportFiles]:
    """Write the reports of several studies; their figures and animations share one pool.

    Parameters
    ----------
    runs
        ``(run, out)`` pairs: each study's report goes into its ``out`` folder.
    workers
        Processes for the render tasks (``<= 1``: in this process).
    animations, interactive
        Whether to make the GIF animations and the interactive 3D views.
    animation_frames
        Frames of each animation.
    progress
        Called as ``progress(done, total, what)`` after every render task.

    Returns
    -------
    list of ReportFiles
    """
    tasks = []
    for run, out in runs:
        Path(out).mkdir(parents=True, exist_ok=True)
        tasks += _tasks(run, Path(out), animations, animation_frames)
    files = _run_tasks(tasks, workers, progress)
    reports = []
    for run, out in runs:
        own = {name: path for (study, name), path in files.items() if study == run.study.name}
        reports.append(_assemble(run, Path(out), own, interactive))
    return reports


def write_report(run: StudyRun, out: str | Path, *, workers: int = 1, animations: bool = True,
                 interactive: bool = True, animation_frames: int = ANIMATION_FRAMES,
                 progress: Callable[[int, int, str], None] | None = None) -> ReportFiles:
    """Write one study's report into ``out`` (see the module docstring for the files)."""
    return write_reports([(run, out)], workers=workers, animations=animations, interactive=interactive,
                         animation_frames=animation_frames, progress=progress)[0]


def write_index(reports: Sequence[tuple[Study, ReportFiles]], out: str | Path) -> Path:
    """A small HTML page linking several study reports (``ringfold study all``)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    items = []
    for study, files in reports:
        rel = files.html.relative_to(out) if files.html.is_relative_to(out) else files.html
        items.append(f'<li><a href="{html.escape(str(rel))}">{html.escape(study.title)}</a> '
                     f"({len(study.cases)} rings)</li>")
    page = ("<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>ringfold studies</title>"
            f"<style>{_CSS}</style></head><body><h1>ringfold studies</h1><ul>{''.join(items)}</ul></body></html>\n")
    path = out / "index.html"
    path.write_text(page, encoding="utf-8")
    return path
