"""Writing fold results to files: curves as CSV, summaries as JSON.

Contract: serialize stored results; never recompute. NaN and infinities become JSON
``null``; numpy scalars become Python numbers.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

from .analysis import FoldSummary
from .results import FoldResult

__all__ = ["summary_to_json", "write_curves_csv", "write_summary_json"]


def _clean(value):
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def summary_to_json(summary: FoldSummary, **extra) -> str:
    """The summary as a JSON document (``extra`` keys are added at the top level)."""
    data = summary.to_dict()
    data.update(extra)
    return json.dumps(_clean(data), indent=2)


def write_summary_json(summary: FoldSummary, path: str | Path, **extra) -> Path:
    """Write :func:`summary_to_json` to ``path``."""
    path = Path(path)
    path.write_text(summary_to_json(summary, **extra) + "\n")
    return path


def write_curves_csv(result: FoldResult, path: str | Path) -> Path:
    """Write the path columns to CSV.

    Columns: ``theta`` (rad), ``moment_bar``, ``energy_bar`` (normalized, SPEC 3),
    ``moment_Nm``, ``energy_J`` (dimensional), ``path_stable`` (1 where the stability
    index under angle control equals that of the flat start), ``residual``.
    """
    path = Path(path)
    p = result.path
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["theta", "moment_bar", "energy_bar", "moment_Nm", "energy_J", "path_stable", "residual"])
        for row in zip(p.theta, p.moment_bar, p.energy_bar, result.moment, result.energy,
                       (p.stability_parity == 0).astype(int), p.residual_norm):
            w.writerow([f"{row[0]:.10g}", f"{row[1]:.10g}", f"{row[2]:.10g}", f"{row[3]:.10g}",
                        f"{row[4]:.10g}", int(row[5]), f"{row[6]:.3g}"])
    return path
