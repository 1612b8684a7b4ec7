"""Running a sweep: evaluate the designs not yet journaled, then write the store.

Contract: :func:`run_sweep` evaluates every design of a space (or list) whose key is not
in the journal, on a :class:`Backend` (a plain loop, a local Dask cluster or an existing
one: :mod:`ringfold.sweep.backend` is the only module that imports Dask), journals each
finished record where the sweep runs, and consolidates everything into the store. A
sweep that is killed loses at most the designs that were running; started again, it
skips every design whose part exists. A sweep holds the lock ``<store>.lock`` (a file
lock) while it runs: a second sweep on the same store waits for it (``lock_timeout``) or
is refused with a message, so two writers never interleave.
"""

from __future__ import annotations

import contextlib
import enum
import json
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from filelock import FileLock, Timeout

from .._version import __version__
from ..provenance import netcdf_attributes, provenance
from ..files import remove_stale_temporaries
from ..io import json_ready
from ..limits import refuse_enum_value
from .evaluate import design_key, evaluate_design
from .space import MAX_DESIGNS, Design, GridSpace, RandomSpace, SweepSettings
from .store import build_dataset, parts_folder, read_parts, restore_record, save_store, write_part

__all__ = ["MAX_DESIGNS", "Backend", "JournaledRun", "StoreLocked", "SweepOutcome", "check_backend", "list_designs", "run_journaled",
           "run_sweep", "store_lock"]


class Backend(enum.Enum):
    """Where a sweep's designs are folded."""

    _missing_ = classmethod(refuse_enum_value)

    LOCAL = "local"          # a LocalCluster of single-threaded worker processes started here
    SCHEDULER = "scheduler"  # an existing Dask cluster, by its scheduler address
    SERIAL = "serial"        # a plain loop in this process (no Dask)


@dataclass(frozen=True)
class SweepOutcome:
    """What :func:`run_sweep` did.

    Attributes
    ----------
    dataset
        The consolidated store (also written to ``store``).
    store
        Its path.
    computed, reused
        Designs folded by this run, and designs found finished in the journal.
    seconds
        Wall time of the evaluation phase (the backend's start-up included).
    rejected
        Journal parts that could not be used, as ``(path, reason)`` (their designs were
        folded again).
    """

    dataset: Any
    store: Path
    computed: int
    reused: int
    seconds: float
    rejected: tuple = ()


class StoreLocked(RuntimeError):
    """Another sweep is writing the same store (the message names the lock file)."""


def run_sweep(space: GridSpace | RandomSpace | Sequence[Design], store: str | Path, *,
              settings: SweepSettings = SweepSettings(), backend: Backend | str = Backend.LOCAL,
              scheduler: str | None = None, workers: int = 2,
              progress: Callable[[int, int], None] | None = None,
              on_start: Callable[[int, int], None] | None = None, lock_timeout: float = 0.0) -> SweepOutcome:
    """Evaluate every design not yet journaled, then write the consolidated store.

    Parameters
    ----------
    space
        A space, or an explicit list of designs.
    store
        NetCDF path of the store; the journal is ``<store>.parts/``.
    settings
        :class:`SweepSettings` shared by all designs.
    backend
        :class:`Backend` (or its value). ``LOCAL``: a :class:`distributed.LocalCluster` of
        ``workers`` single-threaded processes on this machine; ``SCHEDULER``: the existing
        cluster at ``scheduler``; ``SERIAL``: a plain loop in this process (no Dask).
    progress
        Called as ``progress(done, total)`` after each design of this run.
    on_start
        Called once as ``on_start(to_compute, reused)`` before evaluation starts.
    lock_timeout
        Seconds to wait for another sweep writing the same store to finish (its lock
        ``<store>.lock``); then :class:`StoreLocked` is raised. 0: refuse at once.

    Raises
    ------
    StoreLocked
        When another sweep holds the store's lock.
    """
    backend = check_backend(backend)
    designs = list_designs(space, settings)
    keys = [design_key(d, settings) for d in designs]
    store = Path(store)
    with store_lock(store, lock_timeout):
        run = run_journaled(designs, keys, parts_folder(store), evaluate_design, settings, backend=backend,
                            scheduler=scheduler, workers=workers, progress=progress, on_start=on_start)
        records = [run.records.get(k) or {"status": "error", "message": "not evaluated"} for k in keys]
        attrs = {"ringfold_version": __version__, "settings": json.dumps(settings.to_dict(), sort_keys=True)}
        inputs = {"settings": settings.to_dict(), "designs": len(designs)}
        if hasattr(space, "to_dict"):
            attrs["space"] = json.dumps(space.to_dict(), sort_keys=True)
            attrs["varied"] = ",".join(space.varied)
            inputs["space"] = space.to_dict()
        attrs.update(netcdf_attributes(provenance(inputs, computed=run.computed, reused=run.reused)))
        ds = build_dataset(designs, keys, records, attrs)
        save_store(ds, store)
    return SweepOutcome(ds, store, run.computed, run.reused, run.seconds, run.rejected)


def check_backend(backend: Backend | str) -> Backend:
    """``backend`` as a :class:`Backend`, or a :class:`ValueError` listing the allowed ones."""
    try:
        return Backend(backend)
    except ValueError:
        raise ValueError(f"backend {backend!r} is not allowed; allowed: {[b.value for b in Backend]}") from None


def list_designs(space: GridSpace | RandomSpace | Sequence[Design], settings: SweepSettings) -> list[Design]:
    """The designs of a space (or list), refused beyond :data:`MAX_DESIGNS`."""
    size = getattr(space, "size", None)
    if size is not None and size > MAX_DESIGNS:
        raise ValueError(f"the space has {size} designs; a sweep takes at most {MAX_DESIGNS}")
    designs = list(space.designs(settings)) if hasattr(space, "designs") else list(space)
    if len(designs) > MAX_DESIGNS:
        raise ValueError(f"{len(designs)} designs; a sweep takes at most {MAX_DESIGNS}")
    return designs


@contextlib.contextmanager
def store_lock(store: Path, timeout: float = 0.0) -> Iterator[None]:
    """Hold ``<store>.lock`` (a file lock) while the body runs; :class:`StoreLocked` after ``timeout`` s."""
    lock = FileLock(str(store) + ".lock")
    try:
        lock.acquire(timeout=timeout)
    except Timeout:
        raise StoreLocked(f"another sweep is writing {store} (its lock {store}.lock is held); wait for it to finish, "
                          "or write to another store") from None
    try:
        yield
    finally:
        lock.release()


@dataclass(frozen=True)
class JournaledRun:
    """What :func:`run_journaled` did: ``records`` (``{key: record}``: the journal's and the
    errors of this run), designs ``computed`` and ``reused``, ``seconds``, ``rejected`` parts."""

    records: dict
    computed: int
    reused: int
    seconds: float
    rejected: tuple


def run_journaled(designs: Sequence[Design], keys: Sequence[str], folder: Path,
                  evaluate: Callable[[Design, SweepSettings], dict], settings: SweepSettings, *,
                  backend: Backend | str = Backend.LOCAL, scheduler: str | None = None, workers: int = 2,
                  progress: Callable[[int, int], None] | None = None,
                  on_start: Callable[[int, int], None] | None = None,
                  restore: Callable[[dict], dict] = restore_record) -> JournaledRun:
    """Evaluate, on ``backend``, every design whose key has no part in the journal ``folder``.

    Each finished record is journaled at once (a record with ``status = "error"`` is not:
    the next run retries it); ``restore`` checks a journaled record read back (and
    refuses a corrupt one with :class:`ValueError`). The caller holds the store's lock.
    """
    backend = check_backend(backend)
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(folder)
    remove_stale_temporaries(folder.parent)
    rejected: list = []
    done = read_parts(folder, rejected, restore)
    todo: dict[str, Design] = {}
    for d, k in zip(designs, keys):
        if k not in done and k not in todo:
            todo[k] = d
    reused = len({k for k in keys if k in done})
    if on_start is not None:
        on_start(len(todo), reused)
    count = [0]

    def finished(key: str, record: dict) -> None:
        if record.get("status") == "error":
            done[key] = record
        else:
            write_part(folder, key, todo[key], record)
            done[key] = restore(json_ready(record))
        count[0] += 1
        if progress is not None:
            progress(count[0], len(todo))

    t0 = time.perf_counter()
    if todo:
        if backend is Backend.SERIAL:
            for key, design in todo.items():
                finished(key, evaluate(design, settings))
        else:
            from .backend import evaluate_on_cluster

            evaluate_on_cluster(todo, settings, finished, evaluate=evaluate,
                                scheduler=scheduler if backend is Backend.SCHEDULER else None, workers=workers)
    return JournaledRun(done, len(todo), reused, time.perf_counter() - t0, tuple(rejected))
