"""Running sweep designs on ``dask.distributed``: the only module that imports Dask.

Contract: :func:`evaluate_on_cluster` submits an evaluation function (by default
:func:`ringfold.sweep.evaluate.evaluate_design`; the state atlas submits its own) for
every design to a Dask cluster, in batches that hold a fraction of a second of work each,
and hands each finished record back to a callback *in this process*, in completion order (so the journal is written where the sweep runs, and any
cluster works, whether or not it shares a file system with this machine). The cluster is
either a :class:`distributed.LocalCluster` started here (single-threaded worker processes
bound to the loopback interface, stopped again at the end) or an existing one reached by
its scheduler address (``tcp://host:port``) or a :class:`distributed.Client`.

A task that fails without a record (a worker killed, a missing package on a remote worker)
becomes an ``error`` record with the reason, which :func:`ringfold.sweep.runner.run_sweep` keeps in
the store but does not journal, so the next run retries it.

What this module does not do: scheduling policy, retries, progress display (the caller's
callback sees every finished design) or anything about the physics.
"""

from __future__ import annotations

import contextlib
import logging
import re
import signal
import threading
from collections.abc import Callable, Iterator, Mapping

from distributed import Client, LocalCluster, as_completed

from .evaluate import evaluate_design
from .space import Design, SweepSettings

__all__ = ["BATCH_SECONDS", "ClusterUnavailable", "batch_size", "check_address", "cluster_client", "evaluate_batch",
           "evaluate_on_cluster"]

#: Seconds to wait for a scheduler to answer or for local workers to start.
CONNECT_TIMEOUT = 15

#: What a scheduler address looks like: ``tcp://host:port`` (or tls, ws, wss, ucx), or ``host:port``.
ADDRESS = re.compile(r"^((tcp|tls|ws|wss|ucx)://)?(\[[0-9a-fA-F:]+\]|[A-Za-z0-9_.-]+):[0-9]{1,5}$")


class ClusterUnavailable(RuntimeError):
    """The Dask scheduler could not be reached (the message says where and why)."""


def check_address(address: str) -> str:
    """``address`` if it looks like a scheduler address, else a :class:`ValueError` saying what is allowed."""
    if not isinstance(address, str) or not ADDRESS.match(address.strip()):
        raise ValueError(f"scheduler address {str(address)[:80]!r} is not allowed: give tcp://HOST:PORT "
                         "(the address a running 'dask scheduler' prints)")
    return address.strip()


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    """Start local workers with SIGINT ignored (they inherit it): Ctrl-C, which the terminal
    sends to the whole process group, then reaches only this process, which stops them."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


@contextlib.contextmanager
def _quiet_on_interrupt() -> Iterator[None]:
    """No Dask log noise while an interrupted run closes its cluster."""
    try:
        yield
    except KeyboardInterrupt:
        for name in ("distributed", "tornado", "asyncio"):
            logging.getLogger(name).setLevel(logging.CRITICAL)
        raise


@contextlib.contextmanager
def cluster_client(scheduler: "str | Client | None" = None, workers: int = 2) -> Iterator[Client]:
    """A client of an existing cluster, or of a local one started (and closed) here.

    Parameters
    ----------
    scheduler
        ``None``: start ``LocalCluster(n_workers=workers, threads_per_worker=1)`` on
        127.0.0.1 (its HTTP server on a free loopback port). A string: the address of a running scheduler. A
        :class:`distributed.Client`: used as it is and left open.
    workers
        Worker processes of the local cluster (one thread each: the folds are
        single-threaded numerical code, and one process per core avoids the GIL).
    """
    if isinstance(scheduler, Client):
        yield scheduler
        return
    if scheduler is not None:
        address = check_address(str(scheduler))
        try:
            client = Client(address, timeout=CONNECT_TIMEOUT)
        except (OSError, TimeoutError) as exc:
            raise ClusterUnavailable(f"no Dask scheduler answered at {address} within {CONNECT_TIMEOUT} s "
                                     f"({type(exc).__name__}); start one with 'dask scheduler' and workers with "
                                     "'dask worker ADDRESS', or run without --scheduler") from None
        with client:
            yield client
        return
    if int(workers) < 1:
        raise ValueError(f"workers {workers!r} is outside the allowed range (integers >= 1)")
    # every socket on the loopback interface; the scheduler's HTTP server (which also runs
    # without the dashboard) on a free port rather than 8787, which may be taken. The
    # worker processes log only what is critical: their stderr is the command's, and a
    # worker whose heartbeat meets the scheduler closing after Ctrl-C logs an error with a
    # traceback there (a design's failure is in its record; a worker that dies reaches the
    # client as an exception)
    with _sigint_ignored():
        cluster = LocalCluster(n_workers=int(workers), threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address="127.0.0.1:0", silence_logs=logging.CRITICAL)
    with _quiet_on_interrupt(), cluster, Client(cluster, timeout=CONNECT_TIMEOUT) as client:
        yield client


#: Seconds of work a batch of designs should hold: long enough that Dask's per-task cost
#: (a few ms on a local cluster) is a small fraction of it, short enough that a stopped
#: sweep loses no more than this much finished work per worker.
BATCH_SECONDS = 0.25

#: Most designs in one batch.
MAX_BATCH = 64

#: Batches queued per worker, so a worker starts its next batch without waiting for the client.
IN_FLIGHT_PER_WORKER = 2


def evaluate_batch(evaluate: Callable[[Design, SweepSettings], dict], designs: list[Design],
                   settings: SweepSettings) -> tuple[list[dict], float]:
    """Evaluate ``designs`` one after the other (on a worker); their records and the seconds taken."""
    import time

    t0 = time.perf_counter()
    records = [evaluate(design, settings) for design in designs]
    return records, time.perf_counter() - t0


def batch_size(seconds_per_design: float | None) -> int:
    """Designs per batch for designs that take ``seconds_per_design`` (``None``: not yet measured, 1)."""
    if seconds_per_design is None:
        return 1
    return max(1, min(MAX_BATCH, int(BATCH_SECONDS / max(seconds_per_design, 1e-6))))


def evaluate_on_cluster(todo: Mapping[str, Design], settings: SweepSettings,
                        finished: Callable[[str, dict], None], *, scheduler: "str | Client | None" = None,
                        workers: int = 2,
                        evaluate: Callable[[Design, SweepSettings], dict] = evaluate_design) -> None:
    """Evaluate ``todo`` (``{key: design}``) on a cluster; call ``finished(key, record)`` for each.

    ``evaluate(design, settings)`` runs on the workers (a module-level function, so that
    it pickles by reference). Designs go out in batches (one Dask task each, named
    ``ringfold-designs-<first key>-<count>``), sized from the time per design of the last
    batch back so that a batch holds about :data:`BATCH_SECONDS` of work: the first batches
    hold one design each; :data:`IN_FLIGHT_PER_WORKER` batches per worker are queued at any
    time.
    """
    with cluster_client(scheduler, workers) as client:
        pending = list(todo.items())
        pending.reverse()  # pop() from the end takes the designs in order
        slots = IN_FLIGHT_PER_WORKER * max(1, len(client.scheduler_info().get("workers", {})) or workers)
        latest = [None]  # seconds per design of the last batch back (a worker's first includes its start-up)
        batches = {}

        def submit():
            count = min(batch_size(latest[0]), len(pending))
            batch = [pending.pop() for _ in range(count)]
            keys = [key for key, _ in batch]
            fut = client.submit(evaluate_batch, evaluate, [design for _, design in batch], settings,
                                key=f"ringfold-designs-{keys[0]}-{count}", retries=0)
            batches[fut] = keys
            return fut

        running = as_completed([submit() for _ in range(min(slots, len(pending)))])
        for fut in running:
            keys = batches.pop(fut)
            if fut.status == "finished":
                records, seconds = fut.result()
                latest[0] = seconds / len(keys)
            else:
                exc = fut.exception()
                message = f"task failed on the cluster: {type(exc).__name__}: {exc}"
                records = [{"status": "error", "message": message} for _ in keys]
            fut.release()
            if pending:
                running.add(submit())
            for key, record in zip(keys, records):
                finished(key, record)
