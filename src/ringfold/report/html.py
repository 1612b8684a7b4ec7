"""Study reports: one self-contained HTML file per study, the same table as CSV and Markdown.

Contract: read a :class:`~ringfold.studies.StudyRun` whose folds were already computed
and write, into the study's output folder,

- ``figures/*.png``: the study figures of :mod:`ringfold.plotting.study` (shape grid,
  moment and energy curves, packing ratio, 3D snapshots);
- ``animations/<case>.gif``: one animation per ring (its primary model);
- ``table.csv``, ``table.md``: one row per ring, every model's values, the differences
  between the models and the source study's reported values (SPEC 6) where it gives one;
- ``summaries.json``: the full :class:`~ringfold.analysis.FoldSummary` of every fold;
- ``report.html``: all of it in one file that works offline: figures and animations
  embedded as base64 data, plotly.js inlined, and an interactive 3D view of every fold
  with a ``theta`` slider.

The expensive artefacts (figures, animations) are independent render tasks
(:mod:`ringfold.report.render`) that can run in worker processes; the table is
:mod:`ringfold.report.table`, the interactive view :mod:`ringfold.report.view3d`; this
module assembles the HTML from their files and is the only one that imports plotly.
Nothing here folds a ring: reports read stored results only.
"""

from __future__ import annotations

import base64
import datetime
import html
import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from .._version import __version__
from ..files import write_text_atomic
from ..io import json_ready, summary_to_json
from ..provenance import provenance, result_provenance
from ..studies import JobSource, Study, StudyRun
from .render import ANIMATION_FRAMES, render_tasks, run_render_tasks
from .table import provenance_lines, study_summaries, study_table, table_columns, write_table_csv, write_table_markdown
from .view3d import VIEW_FRAMES, VIEW_SCRIPT, interactive_view_data

__all__ = ["FIGURES", "ReportFiles", "write_index", "write_report", "write_reports"]

FIGURES = {
    "shapes": "Deployed (top) and folded (bottom) shapes per curvature. Folded rings are drawn in their own plane, "
              "the plane the packing ratio is measured in; where both models apply, rod (solid) and full-ring "
              "(dashed) overlay.",
    "curves": "(a) Moment and (b) strain energy against the bending angle, one colour per ring; rod model solid, "
              "full-ring model dashed.",
    "packing": "Packing ratio of the folded ring against the side curvature; numbers give the loops of the folded "
               "state; stars: the 3D finite-element values the source study reports.",
    "snapshots": "Folding path in isometric 3D at theta = 0, pi/4, pi/2, 3pi/4, pi (A, B: loading points).",
}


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
    summaries = study_summaries(run)
    rows = study_table(run, summaries)
    csv_path = write_table_csv(run, out / "table.csv", rows)
    md_path = write_table_markdown(run, out / "table.md", rows)
    summaries_path = out / "summaries.json"
    # one JSON document per fold, as `ringfold fold --json` prints it (NaN -> null), with its provenance
    def _provenance(case, model):
        result = run.results(case).get(model)
        return result_provenance(result, study=run.study.name, case=case) if result is not None else None

    write_text_atomic(summaries_path, "[\n" + ",\n".join(
        summary_to_json(s, case=case, model_used=model.value, provenance=_provenance(case, model))
        for (case, model), s in summaries.items()) + "\n]\n")
    block = provenance({"study": run.study.name, "section": run.study.section, "material": run.study.material,
                        "loading": run.study.loading, "rings": [c.ring.description for c in run.study.cases],
                        "models": [m.value for m in run.study.models]})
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
              '<h2>Provenance</h2><ul id="provenance">',
              f"<li>written by ringfold {html.escape(block['ringfold_version'])} at "
              f"<time>{html.escape(block['created_utc'])}</time> (UTC)</li>",
              f"<li>command line: <code>{html.escape(block['command_line'] or 'none (the Python API)')}</code></li>",
              f"<li>inputs (SI units): <code>{html.escape(json.dumps(json_ready(block['inputs']), sort_keys=True))}"
              "</code>; each fold's own inputs are in <a href=\"summaries.json\">summaries.json</a></li>",
              "</ul>",
              "<h2>Models and mesh</h2><ul>"]
    parts += [f"<li>{html.escape(line)}</li>" for line in provenance_lines(run)]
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
        parts.append(f"<script>{VIEW_SCRIPT}</script>")
    parts += ["</body>", "</html>"]
    html_path = out / "report.html"
    write_text_atomic(html_path, "\n".join(parts))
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
        tasks += render_tasks(run, Path(out), animations, animation_frames)
    files = run_render_tasks(tasks, workers, progress)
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
    return write_text_atomic(path, page)
