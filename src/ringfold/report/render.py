"""The expensive artefacts of a study report, as independent render tasks.

Contract: a study's figure set (:mod:`ringfold.plotting.study`) and one GIF animation
per ring are tasks (:func:`render_tasks`) that :func:`run_render_tasks` runs in this
process or in spawned worker processes (results travel stripped and are reloaded from
the study's cache in the worker). Every task writes its files into the study's output
folder and returns their paths.
"""

from __future__ import annotations

import concurrent.futures
import enum
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

from ..io import load_result
from ..plotting import study as sp
from ..plotting.style import save_figure
from ..results import Model
from ..studies import JobSource, StudyRun
from ..workers import process_pool, stop_pool

__all__ = ["ANIMATION_FRAMES", "RenderKind", "render_tasks", "run_render_tasks"]

#: Frames of each animation.
ANIMATION_FRAMES = 36


class RenderKind(enum.Enum):
    """What a render task makes."""

    FIGURES = "figures"      # the study's figure set
    ANIMATION = "animation"  # the GIF of one fold


@dataclass(frozen=True)
class _RenderTask:
    """One expensive artefact: the study figures, or the animation of one fold."""

    kind: RenderKind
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
    return {"shapes": sp.plot_shape_grid, "curves": sp.plot_moment_energy, "packing": sp.plot_packing,
            "snapshots": sp.plot_snapshot_grid}


def _render(task: _RenderTask) -> dict[str, Path]:
    """Run one task (in a worker: results are reloaded from the cache first)."""
    run = _reloaded(task.run)
    if task.kind is RenderKind.FIGURES:
        folder = task.out / "figures"
        folder.mkdir(parents=True, exist_ok=True)
        files = {}
        for name, make in _figure_makers().items():
            files[name] = save_figure(make(run), folder / f"{name}.png")
        return files
    result = run.result(task.case, task.model)
    case = run.study.case(task.case)
    path = task.out / "animations" / f"{case.slug}.gif"
    # the animation's own title line names the design run (curvature as run, model)
    sp.animate_fold(result, path, frames=task.frames, title=run.study.title)
    return {f"animation:{task.case}": path}


def render_tasks(run: StudyRun, out: Path, animations: bool, frames: int) -> list[_RenderTask]:
    """The render tasks of one study: its figure set, and one animation per ring."""
    primary_model = sp.primary_model
    tasks = []
    if any(o.result is not None for o in run.outcomes):
        tasks.append(_RenderTask(RenderKind.FIGURES, run, out))
    if animations:
        for case in run.study.cases:
            results = run.results(case.label)
            if not results:
                continue
            model = primary_model(case) if primary_model(case) in results else next(iter(results))
            if len(results[model].path) > 1:
                tasks.append(_RenderTask(RenderKind.ANIMATION, run, out, case.label, model, frames))
    return tasks


def run_render_tasks(tasks: list[_RenderTask], workers: int, progress: Callable[[int, int, str], None] | None):
    """Run the tasks (in ``workers`` spawned processes when more than one); ``{(study, name): path}``."""
    files: dict[tuple[str, str], Path] = {}
    total = len(tasks)

    def done(k: int, task: _RenderTask, produced: dict[str, Path]) -> None:
        for name, path in produced.items():
            files[(task.run.study.name, name)] = path
        if progress is not None:
            progress(k, total, f"{task.run.study.name}: {task.kind.value} {task.case}".strip())

    if workers <= 1 or total <= 1:
        for k, task in enumerate(tasks, 1):
            done(k, task, _render(task))
        return files
    # longest first: figure sets, then animations of the biggest folds
    order = sorted(tasks, key=lambda t: (t.kind is not RenderKind.FIGURES,))
    pool = process_pool(min(workers, total))
    try:
        futures = {pool.submit(_render, replace(t, run=_stripped(t.run))): t for t in order}
        for k, future in enumerate(concurrent.futures.as_completed(futures), 1):
            done(k, futures[future], future.result())
    except BaseException:
        stop_pool(pool)
        raise
    pool.shutdown(wait=True)
    return files
