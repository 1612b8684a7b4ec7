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

__all__ = ["json_ready", "load_result", "save_result", "spec_key", "summary_to_json", "write_curves_csv", "write_summary_json"]


def json_ready(value):
    """``value`` with numpy scalars as Python numbers and NaN/inf as ``None`` (JSON has neither)."""
    if isinstance(value, dict):
        return {k: json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def summary_to_json(summary: FoldSummary, **extra) -> str:
    """The summary as a JSON document (``extra`` keys are added at the top level)."""
    data = summary.to_dict()
    data.update(extra)
    return json.dumps(json_ready(data), indent=2)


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


def spec_key(*specs) -> str:
    """A stable hex key for a set of specifications (ring, section, material, model, options...).

    Built from the specifications' ``repr`` (frozen dataclasses and enums print all their
    fields), the package version and :data:`ringfold.results.NUMERICS_REVISION`, so a
    cached result is reused only for the same inputs computed by the same numerics.
    """
    import hashlib

    from . import __version__
    from .results import NUMERICS_REVISION

    text = "|".join([__version__, str(NUMERICS_REVISION)] + [repr(s) for s in specs])
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def save_result(result: FoldResult, path: str | Path) -> Path:
    """Store a :class:`FoldResult` (pickle, written atomically: a crash leaves no partial file)."""
    import os
    import pickle
    import tempfile

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    with os.fdopen(fd, "wb") as fh:
        pickle.dump(result, fh, protocol=pickle.HIGHEST_PROTOCOL)
    os.replace(tmp, path)
    return path


def load_result(path: str | Path) -> FoldResult:
    """Read a result written by :func:`save_result` (only load files you wrote yourself)."""
    import pickle

    with Path(path).open("rb") as fh:
        result = pickle.load(fh)
    if not isinstance(result, FoldResult):
        raise ValueError(f"{path} does not hold a FoldResult")
    return result
