"""Running studies: every fold not cached yet, in parallel, cached as it finishes.

Contract: :func:`run_study` (or :func:`run_studies` for several studies in one pool, or
:func:`run_jobs` for any list of :class:`~ringfold.studies.study.FoldJob`) folds every
job that is not already cached under ``<out>/cache/<spec_key>.fold.npz`` (data, see
:mod:`ringfold.archive`; never a pickle), over a
:class:`concurrent.futures.ProcessPoolExecutor`, and returns what happened to each. A
fold is written to the cache by the worker as soon as it finishes (atomically), so an
interrupted run loses only the folds in flight and a rerun resumes.

What this module does not do: it draws nothing, writes no report
(:mod:`ringfold.report`) and prints nothing: progress goes to the caller's callback.
"""

from __future__ import annotations

import concurrent.futures
import time
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path

from filelock import FileLock, Timeout

from ..archive import SUFFIX, ArchiveError
from ..files import remove_stale_temporaries
from ..io import load_result, save_result
from ..limits import short_text
from ..workers import process_pool, stop_pool
from ..results import FoldResult
from .study import DEFAULT_WORKERS, FoldJob, JobOutcome, JobSource, Study, StudyProgress, StudyRun

__all__ = ["CacheLocked", "run_jobs", "run_studies", "run_study"]


def _cache_file(cache_dir: Path, job: FoldJob) -> Path:
    return cache_dir / f"{job.key}{SUFFIX}"


def _try_load(path: Path) -> tuple[FoldResult | None, str]:
    """The cached result and "", or None and why the file was not usable ("" when missing).

    A file that is not a stored fold of this package (truncated, foreign, a pickle under
    the cache's name) is never executed: it is a miss, reported, and computed again.
    """
    if not path.is_file():
        return None, ""
    try:
        return load_result(path), ""
    except ArchiveError as exc:
        return None, f"cache file {path.name} is not usable ({exc}); computed again"


def _compute(job: FoldJob, path: Path) -> tuple[FoldResult | None, float, str]:
    """Fold ``job`` and cache it; runs in a worker process (or in-process for one worker)."""
    start = time.perf_counter()
    try:
        result = job.run()
    except Exception as exc:  # noqa: BLE001 - one failed ring must not stop the study
        last = traceback.format_exception_only(type(exc), exc)[-1].strip()
        return None, time.perf_counter() - start, short_text(last)
    save_result(result, path)
    return result, time.perf_counter() - start, ""


class CacheLocked(RuntimeError):
    """Another study run is writing the same cache folder."""


def run_jobs(jobs: Sequence[tuple[FoldJob, Path]], *, workers: int = DEFAULT_WORKERS,
             progress: Callable[[StudyProgress], None] | None = None, lock_timeout: float = 0.0) -> list[JobOutcome]:
    """Fold every job not cached yet; jobs are ``(FoldJob, cache_dir)`` pairs.

    Cached jobs are loaded first (and reported); the others run longest first, on
    ``workers`` processes (``workers <= 1``: one by one in this process, which is what
    tests that count calls of :func:`ringfold.fold` need). Each finished fold is cached
    by the process that computed it before it is reported. The workers die with this
    process; on Ctrl-C they are stopped at once (finished folds stay cached). Every cache
    folder is locked (``<cache>/.lock``) while the run lasts: a second run on the same
    folder waits ``lock_timeout`` seconds and is then refused (:class:`CacheLocked`).

    Returns
    -------
    list of JobOutcome
        In the order of ``jobs``; an outcome whose cache file was unusable says so in its
        ``note``.
    """
    folders = sorted({Path(cache_dir) for _, cache_dir in jobs})
    locks = []
    try:
        for folder in folders:
            folder.mkdir(parents=True, exist_ok=True)
            lock = FileLock(str(folder / ".lock"))
            try:
                lock.acquire(timeout=lock_timeout)
            except Timeout:
                raise CacheLocked(f"another study run is writing {folder} (its lock {folder / '.lock'} is held); "
                                  "wait for it to finish") from None
            locks.append(lock)
            remove_stale_temporaries(folder)
        return _run_locked(jobs, workers, progress)
    finally:
        for lock in locks:
            lock.release()


def _run_locked(jobs, workers, progress) -> list[JobOutcome]:
    total = len(jobs)
    outcomes: list[JobOutcome | None] = [None] * total
    done = 0

    def report(i: int, outcome: JobOutcome) -> None:
        nonlocal done
        outcomes[i] = outcome
        done += 1
        if progress is not None:
            progress(StudyProgress(done, total, outcome))

    pending = []
    for i, (job, cache_dir) in enumerate(jobs):
        path = _cache_file(Path(cache_dir), job)
        cached, note = _try_load(path)
        if cached is not None:
            report(i, JobOutcome(job, JobSource.CACHE, cached, 0.0, path))
        else:
            pending.append((i, job, path, note))
    pending.sort(key=lambda item: -item[1].cost)

    def finished(i, job, path, note, result, seconds, error):
        source = JobSource.COMPUTED if result is not None else JobSource.FAILED
        report(i, JobOutcome(job, source, result, seconds, path, error, note))

    if pending and workers <= 1:
        for i, job, path, note in pending:
            finished(i, job, path, note, *_compute(job, path))
    elif pending:
        pool = process_pool(min(workers, len(pending)))
        try:
            futures = {pool.submit(_compute, job, path): (i, job, path, note) for i, job, path, note in pending}
            for future in concurrent.futures.as_completed(futures):
                i, job, path, note = futures[future]
                try:
                    value = future.result()
                except Exception as exc:  # noqa: BLE001 - e.g. a worker killed by the OS
                    value = (None, 0.0, f"{type(exc).__name__}: {short_text(str(exc), 300)}")
                finished(i, job, path, note, *value)
        except BaseException:
            # interrupted: stop the workers now; finished folds are already cached
            stop_pool(pool)
            raise
        pool.shutdown(wait=True)
    return [o for o in outcomes if o is not None]


def run_study(study: Study, out: str | Path, *, workers: int = DEFAULT_WORKERS,
              progress: Callable[[StudyProgress], None] | None = None) -> StudyRun:
    """Fold every ring of ``study`` with its models, caching under ``<out>/cache``.

    Parameters
    ----------
    study
        The study.
    out
        The study's output folder; folds are cached in ``out / "cache"``.
    workers
        Worker processes (``<= 1``: in this process).
    progress
        Called after every finished fold with a :class:`StudyProgress`.

    Returns
    -------
    StudyRun
    """
    return run_studies([(study, Path(out))], workers=workers, progress=progress)[0]


def run_studies(studies: Sequence[tuple[Study, Path]], *, workers: int = DEFAULT_WORKERS,
                progress: Callable[[StudyProgress], None] | None = None) -> list[StudyRun]:
    """:func:`run_study` for several studies in one pool (better use of the cores)."""
    start = time.perf_counter()
    jobs, owner = [], []
    for k, (study, out) in enumerate(studies):
        for job in study.jobs():
            jobs.append((job, Path(out) / "cache"))
            owner.append(k)
    outcomes = run_jobs(jobs, workers=workers, progress=progress)
    wall = time.perf_counter() - start
    return [StudyRun(study, tuple(o for o, k2 in zip(outcomes, owner) if k2 == k), wall)
            for k, (study, _) in enumerate(studies)]
