"""Jobs: full-ring (and slow rod) folds and state catalogs in worker processes, a bounded queue, progress, cancel.

Contract: :class:`JobQueue` runs at most ``max_running`` jobs at once and keeps at most
``max_waiting`` more waiting; a submission beyond that is refused with
:class:`QueueFull` (the server answers HTTP 429), so a flood of requests cannot exhaust
the machine. A job is a fold (:class:`~ringfold.serve.designs.FoldSpecs`) or a state
catalog (:class:`~ringfold.serve.designs.StatesSpecs`); both kinds share the queue and
its bounds. Each running job has its own worker process
(:func:`ringfold.workers.process_pool`: it dies with the server and ignores Ctrl-C) that
folds with the API (:func:`ringfold.serve.worker.run_fold_job`) and reports the fraction
of ``theta_end`` reached through a small shared-memory block, or computes the catalog
(:func:`ringfold.serve.worker.run_states_job`; the catalog reports no progress, so a
running catalog's ``progress`` is ``None``: queued, running, done). Cancelling a waiting
job removes it; cancelling a running one terminates its process at once
(:func:`terminate_worker`). A finished fold is pinned in the
:class:`~ringfold.serve.cache.ResultCache` under its spec key, where the page and the
downloads find it; a finished catalog as a :class:`~ringfold.serve.cache.StoredStates`.
A submission whose specifications are already running or waiting joins that job; one
already computed is a finished job at once.

Jobs live in memory: they are lost when the server stops (its worker processes with
them). The queue must be used from one event loop.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import enum
import logging
import secrets
import time
from collections import OrderedDict
from dataclasses import dataclass, field
from multiprocessing import shared_memory

from ..workers import process_pool, stop_pool
from .cache import ResultCache, StoredFold, StoredStates
from .designs import FoldSpecs, StatesSpecs
from .payloads import notes_of
from .worker import PROGRESS_BYTES, read_progress, run_fold_job, run_states_job

__all__ = ["Job", "JobQueue", "JobState", "QueueFull", "terminate_worker"]

log = logging.getLogger(__name__)


def terminate_worker(pool: concurrent.futures.ProcessPoolExecutor) -> None:
    """Terminate the worker processes of ``pool`` now, then stop it (:func:`ringfold.workers.stop_pool`).

    The processes are taken before the pool shuts down: ``ProcessPoolExecutor.shutdown``
    forgets them (it sets its private ``_processes`` to ``None``), after which
    :func:`~ringfold.workers.stop_pool` finds nothing to terminate and a running fold
    would go on to its end.
    """
    processes = list((getattr(pool, "_processes", None) or {}).values())
    for process in processes:
        if process.is_alive():
            process.terminate()
    for process in processes:
        process.join(timeout=5.0)
        if process.is_alive():  # pragma: no cover - a worker that ignores SIGTERM
            process.kill()
            process.join(timeout=5.0)
    stop_pool(pool)


class JobState(enum.StrEnum):
    """Where a job is."""

    QUEUED = "queued"        # waiting for a free slot
    RUNNING = "running"      # folding in its worker process
    DONE = "done"            # folded (the result's own status says whether the path reached theta_end), or catalogued
    FAILED = "failed"        # the fold or catalog raised, or its worker died
    CANCELLED = "cancelled"  # cancelled by a page (or by the server's shutdown)

    @property
    def finished(self) -> bool:
        return self in (JobState.DONE, JobState.FAILED, JobState.CANCELLED)


class QueueFull(Exception):
    """No room for another job (the message gives the limits)."""


@dataclass(eq=False)
class Job:
    """One fold or state catalog run as a job.

    Attributes
    ----------
    id : str
        Unguessable id (the page's handle to poll and cancel it).
    specs : FoldSpecs or StatesSpecs
        A fold's or a catalog's specifications (:attr:`kind`).
    nodes : int or None
        The nodes the request asked for (the mesh may need more: reported in the notes).
    state : JobState
    message : str
        Why it failed, or the fold's own message (a catalog's count of states) once done.
    """

    id: str
    specs: FoldSpecs | StatesSpecs
    nodes: int | None
    state: JobState = JobState.QUEUED
    message: str = ""
    created: float = field(default_factory=time.monotonic)
    started: float | None = None
    finished: float | None = None
    _progress_block: shared_memory.SharedMemory | None = field(default=None, repr=False)
    _final_progress: float = field(default=0.0, repr=False)
    _pool: concurrent.futures.ProcessPoolExecutor | None = field(default=None, repr=False)
    _task: asyncio.Task | None = field(default=None, repr=False)

    @property
    def key(self) -> str:
        return self.specs.key

    @property
    def kind(self) -> str:
        """``"fold"`` or ``"states"`` (a state catalog)."""
        return "states" if isinstance(self.specs, StatesSpecs) else "fold"

    @property
    def result_path(self) -> str:
        """Where the page finds the result once done (``/api/results/{key}`` or ``/api/stable-states/{key}``)."""
        return f"/api/stable-states/{self.key}" if self.kind == "states" else f"/api/results/{self.key}"

    @property
    def progress(self) -> float | None:
        """Fraction of ``theta_end`` reached (1 once done); ``None`` while a catalog runs (it reports none)."""
        if self.state is JobState.DONE:
            return 1.0
        if self.kind == "states":
            return None if self.state is JobState.RUNNING else 0.0
        block = self._progress_block
        if self.state is JobState.RUNNING and block is not None:
            try:
                return min(1.0, max(0.0, read_progress(block)))
            except (ValueError, TypeError):  # the block was released meanwhile
                return self._final_progress
        return self._final_progress

    def to_dict(self, position: int | None = None) -> dict:
        """The job as the page sees it (``position``: 1-based place in the waiting line)."""
        now = time.monotonic()
        end = self.finished if self.finished is not None else now
        done = self.state is JobState.DONE
        models = self.specs.models if self.kind == "states" else (self.specs.model,)
        return {
            "id": self.id, "kind": self.kind, "state": self.state.value, "progress": self.progress,
            "position": position, "message": self.message, "key": self.key if done else None,
            "result": self.result_path if done else None, "description": self.specs.ring.description,
            "model": None if self.kind == "states" else self.specs.model.value,
            "models": [m.value for m in models], "nodes": self.nodes,
            "elapsed_seconds": None if self.started is None else end - self.started,
        }


class JobQueue:
    """A bounded queue of fold and catalog jobs (see the module docstring).

    Parameters
    ----------
    cache
        Where finished folds and catalogs are pinned (and where already computed
        specifications are found).
    max_running
        Jobs running at once (one worker process each).
    max_waiting
        Jobs allowed to wait for a slot; beyond, :meth:`submit` raises :class:`QueueFull`.
    keep_finished
        Finished jobs remembered for their pages (oldest forgotten first).
    """

    def __init__(self, cache: ResultCache, max_running: int = 2, max_waiting: int = 8, keep_finished: int = 64):
        if max_running < 1 or max_waiting < 0:
            raise ValueError(f"max_running must be >= 1 and max_waiting >= 0, got {max_running} and {max_waiting}")
        self.cache = cache
        self.max_running = max_running
        self.max_waiting = max_waiting
        self.keep_finished = keep_finished
        self._jobs: OrderedDict[str, Job] = OrderedDict()
        self._slots = asyncio.Semaphore(max_running)

    # --- looking ----------------------------------------------------------------------

    def get(self, job_id: str) -> Job | None:
        return self._jobs.get(job_id)

    def _in_state(self, state: JobState) -> list[Job]:
        return [job for job in self._jobs.values() if job.state is state]

    def position(self, job: Job) -> int | None:
        """1-based place of a waiting job in the line (``None`` when it is not waiting)."""
        if job.state is not JobState.QUEUED:
            return None
        return self._in_state(JobState.QUEUED).index(job) + 1

    def describe(self, job: Job) -> dict:
        """:meth:`Job.to_dict` with the job's place in the line."""
        return job.to_dict(self.position(job))

    def stats(self) -> dict:
        """``{"running", "waiting", "max_running", "max_waiting"}``."""
        return {"running": len(self._in_state(JobState.RUNNING)), "waiting": len(self._in_state(JobState.QUEUED)),
                "max_running": self.max_running, "max_waiting": self.max_waiting}

    # --- submitting -------------------------------------------------------------------

    def submit(self, specs: FoldSpecs | StatesSpecs, nodes: int | None = None) -> Job:
        """A job folding (or cataloguing) ``specs``: the one already at work on them, a finished one, or a new one.

        Raises
        ------
        QueueFull
            When ``max_running`` jobs run and ``max_waiting`` wait.
        """
        key = specs.key
        for job in self._jobs.values():
            if job.key == key and not job.state.finished:
                return job
        job = Job(secrets.token_urlsafe(12), specs, nodes)
        if key in self.cache:
            job.state, job.message = JobState.DONE, "already folded" if job.kind == "fold" else "already computed"
            job.started = job.finished = job.created
            self._remember(job)
            return job
        active = len(self._in_state(JobState.RUNNING)) + len(self._in_state(JobState.QUEUED))
        if active >= self.max_running + self.max_waiting:
            raise QueueFull(f"the job queue is full ({self.max_running} running, {self.max_waiting} waiting): wait "
                            "for a job to finish or cancel one")
        self._remember(job)
        job._task = asyncio.get_running_loop().create_task(self._run(job), name=f"ringfold-job-{job.id}")
        return job

    def _remember(self, job: Job) -> None:
        self._jobs[job.id] = job
        finished = [j for j in self._jobs.values() if j.state.finished]
        for old in finished[: max(0, len(finished) - self.keep_finished)]:
            del self._jobs[old.id]

    async def _run(self, job: Job) -> None:
        try:
            async with self._slots:
                if job.state is JobState.CANCELLED:
                    return
                job.state, job.started = JobState.RUNNING, time.monotonic()
                if job.kind == "states":
                    await self._catalog(job)
                else:
                    await self._fold(job)
        except asyncio.CancelledError:
            job.state = JobState.CANCELLED
        finally:
            job.finished = time.monotonic()

    async def _fold(self, job: Job) -> None:
        block = shared_memory.SharedMemory(create=True, size=PROGRESS_BYTES)
        block.buf[:PROGRESS_BYTES] = bytes(PROGRESS_BYTES)
        job._progress_block = block
        pool = job._pool = process_pool(1)
        s = job.specs
        try:
            ok, result = await _outcome(job, pool.submit(run_fold_job, (s.ring, s.section, s.material, s.loading,
                                                                        s.model, s.options), block.name), "fold")
        finally:
            job._final_progress = read_progress(block)
            job._progress_block = None
            block.close()
            block.unlink()
            pool.shutdown(wait=False, cancel_futures=True)
            job._pool = None
        if not ok or job.state is JobState.CANCELLED:
            return
        self.cache.pin(StoredFold(job.key, job.specs, result, notes_of(result, job.nodes)))
        job.state, job.message = JobState.DONE, result.message
        log.info("job %s done: %s (%s)", job.id, s.ring.description, result.status.value)

    async def _catalog(self, job: Job) -> None:
        pool = job._pool = process_pool(1)
        try:
            ok, payload = await _outcome(job, pool.submit(run_states_job, job.specs.arguments()), "catalog")
        finally:
            pool.shutdown(wait=False, cancel_futures=True)
            job._pool = None
        if not ok or job.state is JobState.CANCELLED:
            return
        self.cache.pin(StoredStates(job.key, job.specs, payload))
        stable = len(payload["stable"])
        job.state = JobState.DONE
        job.message = f"{len(payload['states'])} state(s), {stable} stable, in {payload['seconds']:.1f} s"
        log.info("job %s done: states of %s (%s)", job.id, job.specs.ring.description, job.message)

    # --- cancelling -------------------------------------------------------------------

    async def cancel(self, job: Job) -> Job:
        """Cancel ``job``: a waiting one leaves the line, a running one's process is terminated.

        Cancelling a finished job changes nothing.
        """
        if job.state is JobState.QUEUED:
            job.state = JobState.CANCELLED
            if job._task is not None:
                job._task.cancel()
        elif job.state is JobState.RUNNING:
            job.state = JobState.CANCELLED
            pool = job._pool
            if pool is not None:
                # waits (at most seconds) for the terminated process: not on the event loop
                await asyncio.to_thread(terminate_worker, pool)
        return job

    async def shutdown(self) -> None:
        """Cancel every waiting and running job (the server is stopping)."""
        for job in list(self._jobs.values()):
            if not job.state.finished:
                await self.cancel(job)
        tasks = [job._task for job in self._jobs.values() if job._task is not None and not job._task.done()]
        if tasks:
            await asyncio.wait(tasks, timeout=10.0)


async def _outcome(job, future: concurrent.futures.Future, what: str) -> tuple[bool, object]:
    """``(True, value)`` of a worker's ``future``, or ``(False, None)`` with ``job`` marked
    failed: its worker died (unless the job was cancelled, which kills it) or the ``what``
    (fold, catalog) raised, the error being the job's outcome shown to the page."""
    try:
        return True, await asyncio.wrap_future(future)
    except concurrent.futures.process.BrokenProcessPool:
        if job.state is not JobState.CANCELLED:
            job.state, job.message = JobState.FAILED, f"the worker process died before the {what} ended"
    except Exception as exc:  # noqa: BLE001 - reported on the job
        job.state, job.message = JobState.FAILED, f"{type(exc).__name__}: {exc}"
        log.info("job %s failed: %s", job.id, job.message)
    return False, None
