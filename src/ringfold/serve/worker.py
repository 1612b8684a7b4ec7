"""The body of a job: one fold or one state catalog in a worker process, a fold's progress in shared memory.

Contract: :func:`run_fold_job` and :func:`run_states_job` run in a worker process
started by :mod:`ringfold.serve.jobs` (:func:`ringfold.workers.process_pool`: it dies
with the server and ignores Ctrl-C). :func:`run_fold_job` folds with the API's
:func:`ringfold.fold.fold` and writes the fraction of ``theta_end`` reached into the
first 8 bytes (a float64) of the shared-memory block named by the server, which reads it
when a page asks; the result returns to the server through the pool.
:func:`run_states_job` computes the catalog with the API's
:func:`ringfold.states.catalog.state_catalog` (which reports no progress: the job is
only queued, running or done) and returns the page's payload
(:func:`ringfold.serve.payloads.states_payload`: plain data, the outlines drawn here, so
that the server only stores it). This module imports only the numerics, so a worker
starts without the web framework.

What this module does not do: decide anything (the specifications were checked by the
server) or stop itself: the server cancels a job by terminating its process.
"""

from __future__ import annotations

import struct
from multiprocessing import shared_memory

from ..results import FoldResult

__all__ = ["PROGRESS_BYTES", "read_progress", "run_fold_job", "run_states_job"]

#: Size of a job's progress block: one float64, the fraction of ``theta_end`` reached.
PROGRESS_BYTES = 8


def read_progress(block: shared_memory.SharedMemory) -> float:
    """The fraction written by :func:`run_fold_job` into ``block`` (0 before the first step)."""
    return float(struct.unpack_from("d", block.buf, 0)[0])


def run_fold_job(fold_arguments: tuple, progress_name: str) -> FoldResult:
    """Fold ``(ring, section, material, loading, model, options)`` reporting progress in ``progress_name``.

    Returns
    -------
    FoldResult
        The API's result (its status says whether the path reached ``theta_end``).
    """
    from ..fold import fold

    ring, section, material, loading, model, options = fold_arguments
    block = shared_memory.SharedMemory(name=progress_name)

    def progress(fraction: float) -> None:
        struct.pack_into("d", block.buf, 0, float(fraction))

    try:
        return fold(ring, section, material, loading=loading, model=model, options=options, progress=progress)
    finally:
        block.close()


def run_states_job(catalog_arguments: tuple) -> dict:
    """The catalog of ``(ring, section, material, models, max_loops)`` as the page's payload.

    Returns
    -------
    dict
        :func:`ringfold.serve.payloads.states_payload` of
        :func:`ringfold.states.catalog.state_catalog` (JSON-ready).
    """
    from ..states.catalog import state_catalog
    from .payloads import states_payload

    ring, section, material, models, max_loops = catalog_arguments
    catalog = state_catalog(ring, section, material, models=models, max_loops=max_loops)
    return states_payload(catalog)
