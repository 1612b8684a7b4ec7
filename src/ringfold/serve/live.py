"""Live refolds: rod-model folds off the event loop, newest request first, through the cache.

Contract: :class:`LiveFolder` folds :class:`~ringfold.serve.designs.FoldSpecs` on a small
thread pool (the event loop never waits for a fold), answers from the
:class:`~ringfold.serve.cache.ResultCache` when the same specifications were folded
before, and drops work that a newer request of the same page made useless: each
request carries the page's ``client`` id and a ``seq`` that grows with every request,
and a request that reaches a worker after a larger ``seq`` of its client arrived is
refused with :class:`Superseded` before any work. :meth:`LiveFolder.start_warming`
loads the numerical kernels in a thread at server start (a first fold after a cold
start otherwise waits for the numba cache or a compile) and records when they are warm.

What this module does not do: run long folds (those are jobs, :mod:`ringfold.serve.jobs`)
or interrupt a fold that has started (a live fold takes tens of milliseconds).
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import logging
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from typing import TypeVar

from .cache import ResultCache, StoredFold
from .designs import FoldSpecs

__all__ = ["LiveFolder", "Superseded"]

log = logging.getLogger(__name__)

T = TypeVar("T")

#: Pages whose latest ``seq`` is remembered (least recently seen forgotten first).
MAX_CLIENTS = 4096


class Superseded(Exception):
    """A request made useless by a newer one of the same page (nothing was computed).

    Attributes
    ----------
    seq, latest : int
        The request's ``seq`` and the newest ``seq`` of its client.
    """

    def __init__(self, seq: int, latest: int):
        self.seq, self.latest = seq, latest
        super().__init__(f"request {seq} was superseded by request {latest} of the same page; nothing was computed")


def fold_stored(specs: FoldSpecs, notes: list[str] | None = None) -> StoredFold:
    """Fold ``specs`` (the API's :func:`ringfold.fold.fold`) and wrap the result for the cache."""
    from ..fold import fold

    result = fold(specs.ring, specs.section, specs.material, loading=specs.loading, model=specs.model,
                  options=specs.options)
    return StoredFold(specs.key, specs, result, list(notes or []))


class LiveFolder:
    """Folds and payloads on a thread pool, superseded requests dropped, results cached.

    Parameters
    ----------
    cache
        Where folds are looked up and stored.
    workers
        Threads folding at once. One by default: the rod model's compiled kernels hold the
        GIL, so a second folding thread only adds contention (measured: 25 folds/s with
        one thread, 16-19 with two, under 20 concurrent clients on 2 cores).

    The analyses (summary, folded shape, 3D view) run on a thread of their own, so a
    refold never waits for the analysis of the previous design; figures and exports on a
    third (a NetCDF file or a figure takes up to a second).
    """

    def __init__(self, cache: ResultCache, workers: int = 1):
        self.cache = cache
        self.executor = concurrent.futures.ThreadPoolExecutor(max_workers=workers,
                                                              thread_name_prefix="ringfold-live")
        self.analyses = concurrent.futures.ThreadPoolExecutor(max_workers=1, thread_name_prefix="ringfold-analysis")
        self.files = concurrent.futures.ThreadPoolExecutor(max_workers=1, thread_name_prefix="ringfold-files")
        self._latest: OrderedDict[str, int] = OrderedDict()
        self._lock = threading.Lock()
        self.warm = threading.Event()
        self.warm_seconds: float | None = None
        self.warm_error: str | None = None
        self.superseded = 0
        self.folded = 0

    # --- newest request first ---------------------------------------------------------

    def note_request(self, client: str | None, seq: int) -> None:
        """Record that ``client`` sent request ``seq`` (the newest one counts)."""
        if client is None:
            return
        with self._lock:
            latest = self._latest.get(client, -1)
            self._latest[client] = max(latest, seq)
            self._latest.move_to_end(client)
            while len(self._latest) > MAX_CLIENTS:
                self._latest.popitem(last=False)

    def check_current(self, client: str | None, seq: int) -> None:
        """Raise :class:`Superseded` when ``client`` has sent a request newer than ``seq``."""
        if client is None:
            return
        with self._lock:
            latest = self._latest.get(client, seq)
        if latest > seq:
            self.superseded += 1
            raise Superseded(seq, latest)

    async def _in_thread(self, executor: concurrent.futures.Executor, work: Callable[[], T]) -> T:
        return await asyncio.get_running_loop().run_in_executor(executor, work)

    # --- the work ---------------------------------------------------------------------

    async def fold(self, specs: FoldSpecs, client: str | None = None, seq: int = 0) -> tuple[StoredFold, bool]:
        """The stored fold of ``specs`` and whether it came from the cache.

        Raises
        ------
        Superseded
            When a newer request of ``client`` arrived before a worker took this one.
        """
        self.note_request(client, seq)
        stored = self.cache.get(specs.key)
        if stored is not None:
            return stored, True

        def work() -> StoredFold:
            self.check_current(client, seq)
            again = self.cache.get(specs.key)  # folded by another request meanwhile
            if again is not None:
                return again
            stored = fold_stored(specs)
            self.folded += 1
            return self.cache.put(stored)

        return await self._in_thread(self.executor, work), False

    async def analysis(self, stored: StoredFold, client: str | None = None, seq: int = 0) -> bytes:
        """:meth:`StoredFold.analysis_json` on the pool (superseded like :meth:`fold`)."""
        def work() -> bytes:
            self.check_current(client, seq)
            return stored.analysis_json()

        return await self._in_thread(self.analyses, work)

    async def in_files_thread(self, work: Callable[[], T]) -> T:
        """Run ``work`` (a figure, an export) on the one thread that makes files."""
        return await self._in_thread(self.files, work)

    # --- warming up -------------------------------------------------------------------

    def start_warming(self) -> threading.Thread:
        """Load the rod model's kernels and the analysis in a thread; :attr:`warm` is set when done."""
        def warm_up() -> None:
            t0 = time.perf_counter()
            try:
                from ..geometry import PolygonRing
                from ..results import Model
                from ..rod.options import RodOptions
                from ..section import Material, Section

                specs = FoldSpecs(PolygonRing(6, 0.0), Section(), Material(), Model.ROD, RodOptions())
                fold_stored(specs).analysis()
            except Exception as exc:  # noqa: BLE001 - reported on the page; folds will show the real error
                self.warm_error = f"{type(exc).__name__}: {exc}"
                log.exception("warming up the numerical kernels failed")
            finally:
                self.warm_seconds = time.perf_counter() - t0
                self.warm.set()
                log.info("numerical kernels warm in %.1f s", self.warm_seconds)

        thread = threading.Thread(target=warm_up, name="ringfold-warm-up", daemon=True)
        thread.start()
        return thread

    def shutdown(self) -> None:
        """Stop the pools (running folds finish; queued ones are dropped)."""
        for pool in (self.executor, self.analyses, self.files):
            pool.shutdown(wait=False, cancel_futures=True)
