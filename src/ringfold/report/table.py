"""The study table: one row per ring, every model's values, their differences, the references.

Contract: reads a :class:`~ringfold.studies.StudyRun` whose folds were computed and
builds the rows (:func:`study_table`, raw values by column key), writes them as CSV
(full precision) and Markdown, and says how the folds were computed
(:func:`provenance_lines`: the options and versions stored in the results).
"""

from __future__ import annotations

import csv
import io
import dataclasses
import enum
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import analysis
from ..analysis import FoldSummary
from ..files import write_text_atomic
from ..fold import MODELS
from ..plotting.style import MODEL_LABELS
from ..results import FoldResult, Model
from ..studies import JobSource, Study, StudyRun
from ..units import GPA, MM

__all__ = ["Column", "describe_options", "provenance_lines", "study_summaries", "study_table", "table_columns",
           "table_markdown", "write_table_csv", "write_table_markdown"]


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

#: The columns of the full-ring fold with self-contact (``Study.contact``).
_WITH_CONTACT = (
    ("peak_moment", "peak M̄", "float"),
    ("energy_at_pi", "Ū(π)", "float"),
    ("packing_ratio", "packing", "percent"),
    ("loops", "loops", "int"),
    ("state", "classification", "text"),
    ("theta_end", "θ reached", "float"),
    ("min_gap", "smallest gap / contact distance − 1", "float"),
    ("passes_through_itself", "passes through itself", "bool"),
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
        name = MODEL_LABELS[m]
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
    if study.contact and Model.DER in study.models:
        cols.append(Column("der_passes_through_itself", f"passes through itself ({MODEL_LABELS[Model.DER]})", "bool"))
        for key, header, kind in _WITH_CONTACT:
            cols.append(Column(f"der_contact_{key}", f"{header} ({MODEL_LABELS[Model.DER]}, with contact)", kind))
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


def study_summaries(run: StudyRun) -> dict[tuple[str, Model], FoldSummary]:
    out = {}
    for o in run.outcomes:
        if o.result is not None and len(o.result.path) and not o.job.contact:
            out[(o.job.case, o.job.model)] = analysis.summarize(o.result)
    return out


def _contact_values(run: StudyRun, case: str) -> dict:
    """The ``der_contact_*`` values of ``case`` (None where its fold with contact is missing)."""
    o = run.outcome(case, Model.DER, contact=True)
    if o is None or o.result is None or not len(o.result.path):
        return {f"der_contact_{key}": None for key, _, _ in _WITH_CONTACT}
    s = analysis.summarize(o.result)
    gaps = np.asarray(o.result.model_data.get("contact_min_gap", []), dtype=float)
    gaps = gaps[np.isfinite(gaps)]
    values = {"peak_moment": s.peak_moment, "energy_at_pi": s.energy_at_pi, "packing_ratio": s.packing_ratio,
              "loops": s.loops, "state": s.state.value, "theta_end": float(o.result.path.theta[-1]),
              "min_gap": float(gaps.min()) if len(gaps) else None,
              "passes_through_itself": s.extra.get("passes_through_itself")}
    return {f"der_contact_{key}": values[key] for key, _, _ in _WITH_CONTACT}


def study_table(run: StudyRun, summaries: dict | None = None) -> list[dict]:
    """One row per ring: raw values by :func:`table_columns` key (None where missing)."""
    summaries = study_summaries(run) if summaries is None else summaries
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
        if run.study.contact:
            row["der_passes_through_itself"] = der.extra.get("passes_through_itself") if der else None
            row.update(_contact_values(run, case.label))
        for key, _, _ in _REPORTED:
            row[f"reported_{key}"] = case.reported.get(key)
        rows.append(row)
    return rows


def write_table_csv(run: StudyRun, path: str | Path, rows: list[dict] | None = None) -> Path:
    """The study table as CSV (header: column keys; full precision)."""
    rows = study_table(run) if rows is None else rows
    cols = table_columns(run.study)
    buffer = io.StringIO()
    w = csv.writer(buffer)
    w.writerow([c.key for c in cols])
    for row in rows:
        w.writerow([c.csv(row.get(c.key)) for c in cols])
    return write_text_atomic(path, buffer.getvalue())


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
    text = f"# {run.study.title}\n\n" + "\n".join(f"- {line}" for line in provenance_lines(run)) + "\n\n"
    text += table_markdown(run, rows)
    if run.study.all_notes:
        text += "\n" + "\n".join(f"- {n}" for n in run.study.all_notes) + "\n"
    return write_text_atomic(path, text)


def _option_text(value) -> str:
    if isinstance(value, enum.Enum):
        return str(value.value)
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def describe_options(options) -> str:
    """``Name(field=value, ...)`` of frozen model options, enums by value."""
    if not dataclasses.is_dataclass(options):
        return repr(options)
    fields = ", ".join(f"{f.name}={_option_text(getattr(options, f.name))}" for f in dataclasses.fields(options))
    return f"{type(options).__name__}({fields})"


def provenance_lines(run: StudyRun) -> list[str]:
    """How the study's folds were computed: per model, the options and ringfold version stored
    in its results (the study's own settings for a model without any result), then the
    shared section, material and loading."""
    study = run.study
    lines = []
    for model in study.models:
        results = [o.result for o in run.outcomes if o.job.model is model and o.result is not None]
        if results:
            options = {describe_options(r.options): None for r in results}
            versions = sorted({r.version for r in results})
            source = f"computed by ringfold {', '.join(versions)}"
        else:
            options = {describe_options(j.options): None for j in study.jobs() if j.model is model}
            source = "no result"
        line = f"{MODEL_LABELS[model]} model ({MODELS[model].name}): {'; '.join(options)} ({source})"
        if model is Model.DER:
            line += f"; {study.nodes_per_layer} nodes per layer"
        lines.append(line)
    s, m = study.section, study.material
    lines.append(f"section t = {s.thickness / MM:g} mm, h = {s.height / MM:g} mm; E = {m.youngs_modulus / GPA:g} GPa, "
                 f"nu = {m.poisson_ratio:g}; folded to theta = {study.loading.theta_end:.4f} rad")
    return lines
