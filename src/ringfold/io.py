"""Writing fold results to files: curves as CSV, summaries as JSON, stored folds; cache keys.

Contract: serialize stored results; never recompute. NaN and infinities become JSON
``null``; numpy scalars become Python numbers. Files that other runs read back (stored
folds, journals, stores) are written atomically: to a temporary file in the same folder,
flushed to disk, then renamed over the target, so a crash never leaves half a file.
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import json
import math
import os
import pickle
import tempfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from ._version import __version__
from .analysis import FoldSummary
from .results import NUMERICS_REVISION, FoldResult

__all__ = ["atomic_path", "json_ready", "load_result", "remove_stale_temporaries", "save_result", "spec_key",
           "summary_to_json", "write_curves_csv", "write_summary_json", "write_text_atomic"]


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
    text = "|".join([__version__, str(NUMERICS_REVISION)] + [repr(s) for s in specs])
    return hashlib.sha256(text.encode()).hexdigest()[:20]


#: Suffix of the temporary files of :func:`atomic_path` (``<name>.<random>.tmp``).
TEMPORARY_SUFFIX = ".tmp"


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path next to ``path``; renamed over ``path`` when the block succeeds.

    Write the file at the yielded path (any writer: ``open``, xarray, ...). On success it
    is flushed to disk and atomically replaces ``path``; on any exception (including
    ``KeyboardInterrupt``) the temporary file is removed and ``path`` is untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name + ".", suffix=TEMPORARY_SUFFIX)
    os.close(fd)
    try:
        yield Path(tmp)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_path`)."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return Path(path)


def remove_stale_temporaries(folder: str | Path) -> None:
    """Delete the temporary files an interrupted :func:`atomic_path` left in ``folder``."""
    folder = Path(folder)
    if folder.is_dir():
        for tmp in folder.glob(f"*{TEMPORARY_SUFFIX}"):
            tmp.unlink(missing_ok=True)


def save_result(result: FoldResult, path: str | Path) -> Path:
    """Store a :class:`FoldResult` (pickle, written atomically: a crash leaves no partial file)."""
    with atomic_path(path) as tmp, tmp.open("wb") as fh:
        pickle.dump(result, fh, protocol=pickle.HIGHEST_PROTOCOL)
    return Path(path)


def load_result(path: str | Path) -> FoldResult:
    """Read a result written by :func:`save_result` (only load files you wrote yourself)."""
    with Path(path).open("rb") as fh:
        result = pickle.load(fh)
    if not isinstance(result, FoldResult):
        raise ValueError(f"{path} does not hold a FoldResult")
    return result
