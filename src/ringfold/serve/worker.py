"""The body of a job: one fold in a worker process, its progress in shared memory.

Contract: :func:`run_fold_job` runs in a worker process started by
:mod:`ringfold.serve.jobs` (:func:`ringfold.workers.process_pool`: it dies with the
server and ignores Ctrl-C). It folds with the API's :func:`ringfold.fold.fold` and
writes the fraction of ``theta_end`` reached into the first 8 bytes (a float64) of the
shared-memory block named by the server, which reads it when a page asks; the result
returns to the server through the pool. This module imports only the numerics, so a
worker starts without the web framework.

What this module does not do: decide anything (the specifications were checked by the
server) or stop itself: the server cancels a job by terminating its process.
"""

from __future__ import annotations

import struct
from multiprocessing import shared_memory

from ..results import FoldResult

__all__ = ["PROGRESS_BYTES", "read_progress", "run_fold_job"]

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
