"""Helpers shared by several test modules (import them: ``from tests.support import ...``).

A reduced study shared by the study, report and export tests.

Two hexagons of the source study (``c = -1.8``, ``c = 0``), each folded with the rod
model and the full-ring model on a coarse mesh (120 nodes: about 4 s a fold). The folds
are cached in one folder per test session, so the first module that needs them folds
them (with two worker processes: the pool path of the runner) and the others load them.
"""

from __future__ import annotations

from pathlib import Path

from ringfold.studies import Study, StudyRun, builtin_study, run_study

LABELS = ("c = -1.8", "c = 0")
NODES = 120


def reduced_study() -> Study:
    return builtin_study("hexagon", nodes_per_layer=NODES).reduced(list(LABELS))


def reduced_run(tmp_path_factory) -> tuple[StudyRun, Path]:
    """The reduced study's run and its output folder (computed once per session)."""
    out = tmp_path_factory.getbasetemp() / "reduced-hexagon"
    return run_study(reduced_study(), out, workers=2), out
