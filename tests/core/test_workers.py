"""The worker pool: stop_pool ends running work at once, the parent stays alive."""

from __future__ import annotations

import multiprocessing.connection
import time

from ringfold.workers import process_pool, stop_pool


def test_stop_pool_terminates_a_running_worker_while_the_parent_lives_on():
    pool = process_pool(1)
    future = pool.submit(time.sleep, 60.0)
    deadline = time.monotonic() + 60.0
    while not future.running() and time.monotonic() < deadline:
        time.sleep(0.05)
    workers = list(pool._processes.values())
    assert len(workers) == 1 and workers[0].is_alive()

    started = time.monotonic()
    stop_pool(pool)
    elapsed = time.monotonic() - started

    ended = workers[0].exitcode is not None or multiprocessing.connection.wait([workers[0].sentinel], 0)
    assert ended, "the worker still runs its 60 s task after stop_pool"
    assert elapsed < 10.0, f"stop_pool waited {elapsed:.1f} s instead of terminating the worker"


def _blas_threads() -> list[int]:
    import numpy  # noqa: F401 - loads OpenBLAS, which threadpoolctl then finds
    from threadpoolctl import threadpool_info

    return [info["num_threads"] for info in threadpool_info() if info["user_api"] == "blas"]


def test_workers_run_blas_with_one_thread():
    """Each worker's BLAS has one thread (the pool is the parallelism); this process's
    own BLAS is left as it was."""
    before = _blas_threads()
    pool = process_pool(2)
    try:
        counts = [pool.submit(_blas_threads).result(timeout=120) for _ in range(2)]
    finally:
        stop_pool(pool)
    assert all(c == [1] for c in counts), counts
    assert _blas_threads() == before
