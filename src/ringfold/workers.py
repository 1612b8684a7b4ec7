"""Worker processes that die with their parent and stop at once when interrupted (physics-free).

Contract: :func:`process_pool` is a :class:`concurrent.futures.ProcessPoolExecutor`
whose spawned workers (a) are killed by the kernel when the process that started them
dies, even by ``SIGKILL`` (Linux ``prctl(PR_SET_PDEATHSIG)``; elsewhere a watchdog thread
that exits when the parent is gone), and (b) ignore ``SIGINT``, so that Ctrl-C, which the
terminal sends to the whole process group, reaches only the parent; the parent then calls
:func:`stop_pool`, which terminates the workers instead of waiting for their folds; and (c)
run their BLAS and OpenMP libraries with one thread each (the pool's workers are the
parallelism: on two cores, two workers with two BLAS threads each made the banded
factorisations of a contact fold about five times slower).

:func:`start_helper` starts one more such process for a first run, whose kernels are not in
numba's on-disk cache yet: it compiles a share of them into the cache while the caller
compiles the rest, then the caller loads that share from the cache (the same compiler and
types, so the same machine code).
"""

from __future__ import annotations

import concurrent.futures
import ctypes
import importlib
import multiprocessing
import multiprocessing.connection
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterable
from pathlib import Path

__all__ = ["PROCESSES_VARIABLE", "CompileHelper", "cached_code", "helper_available", "process_pool", "start_helper",
           "stop_pool"]

#: Environment variable: ``1`` keeps a first run's compile in its own process (no helper).
PROCESSES_VARIABLE = "RINGFOLD_COMPILE_PROCESSES"
#: Seconds to wait for a helper before compiling its share here instead.
HELPER_TIMEOUT = 300.0

_PR_SET_PDEATHSIG = 1


#: The variables that size the thread pools of OpenBLAS, OpenMP and MKL when they load.
ONE_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def _one_blas_thread() -> None:
    """One thread for the numerical libraries of this process: by the environment for
    those not loaded yet, by ``threadpoolctl`` for those already loaded (a parent script
    that imported numpy is imported again by a spawned worker before its initializer)."""
    for var in ONE_THREAD_VARIABLES:
        os.environ[var] = "1"
    if "numpy" in sys.modules:
        from threadpoolctl import threadpool_limits

        threadpool_limits(1)


def _die_with_parent(parent: int) -> None:
    """Worker initializer: follow the parent's death, leave Ctrl-C to the parent, run the
    numerical libraries single-threaded."""
    _one_blas_thread()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL("libc.so.6", use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
        except OSError:  # pragma: no cover - no libc: the watchdog below still works
            pass
    if os.getppid() != parent:  # the parent died before prctl took effect
        os._exit(1)

    def watchdog():
        while True:
            time.sleep(1.0)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watchdog, name="ringfold-parent-watchdog", daemon=True).start()


def process_pool(workers: int) -> concurrent.futures.ProcessPoolExecutor:
    """A pool of ``workers`` spawned processes that die with this one and ignore SIGINT.

    Spawned (not forked): workers start clean, with no inherited threads, locks or
    matplotlib state.
    """
    return concurrent.futures.ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                                                  initializer=_die_with_parent, initargs=(os.getpid(),))


def stop_pool(pool: concurrent.futures.ProcessPoolExecutor) -> None:
    """Stop ``pool`` now: cancel what has not started and terminate the running workers.

    Finished work is not affected (results written by the workers stay); running work is
    lost. Used on Ctrl-C and on any error that ends a run early.
    """
    # the executor keeps its worker processes in a private mapping (which shutdown() clears:
    # take them first); terminating them is the only way not to wait for a long fold
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive():
            process.terminate()
    deadline = time.monotonic() + 5.0
    for process in processes:
        if not _ended(process, max(0.0, deadline - time.monotonic())):  # pragma: no cover
            process.kill()  # a worker that ignores SIGTERM
            _ended(process, 5.0)


def _ended(process: multiprocessing.process.BaseProcess, timeout: float) -> bool:
    """Whether ``process`` has ended within ``timeout`` seconds.

    Judged by its sentinel (readable once the process is gone), not by ``is_alive()``: the
    executor's own thread may reap the worker first, and ``is_alive()`` then reports a
    dead worker as alive until that thread has recorded the exit code.
    """
    if process.exitcode is not None:
        return True
    try:
        return bool(multiprocessing.connection.wait([process.sentinel], timeout))
    except (OSError, ValueError):  # pragma: no cover - the executor closed the process object
        return True


# --- compiling a first run's kernels in two processes ----------------------------------

def cached_code(kernel) -> bool | None:
    """Whether numba's cache index holds machine code of ``kernel`` for this source and this CPU
    (an index written for an older source reads as empty); ``None`` if the index cannot be read."""
    try:
        index = kernel._cache._cache_file._load_index()  # {} when missing or stale
        target = kernel.targetctx.codegen().magic_tuple()
    except Exception:  # a numba whose cache layout differs
        return None
    return any(key[1] == target for key in index)


def helper_available() -> bool:
    """Whether a first run may compile in a helper process: a second core, numba's JIT on, and
    :data:`PROCESSES_VARIABLE` not ``1``."""
    if os.environ.get(PROCESSES_VARIABLE, "").strip() == "1" or os.environ.get("NUMBA_DISABLE_JIT", "0") != "0":
        return False
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return cores >= 2


class CompileHelper:
    """A child process compiling a share of the kernels into numba's on-disk cache."""

    def __init__(self, process: subprocess.Popen):
        self.process = process

    def join(self, timeout: float = HELPER_TIMEOUT) -> bool:
        """Wait for the child; whether it finished its share (on a timeout it is stopped, and
        whoever runs those kernels next compiles them)."""
        try:
            return self.process.wait(timeout) == 0
        except subprocess.TimeoutExpired:
            self.stop()
            return False

    def stop(self) -> None:
        """Stop the child now if it still runs (the caller failed, or gave up waiting)."""
        if self.process.poll() is None:
            self.process.kill()
        self.process.wait()


def start_helper(share: str, kernels: Iterable) -> CompileHelper | None:
    """Start compiling a share of a first run's kernels in a child process, if that helps.

    ``share`` names a function of no arguments, ``"package.module:function"``, that runs the
    share's kernels once (on a small problem of the right types); ``kernels`` are the
    share's numba dispatchers. Nothing starts when the cache already holds them all, when
    only one core is available, or when :data:`PROCESSES_VARIABLE` is ``1``. The child
    ignores Ctrl-C (the parent handles it) and dies with the parent; its output is dropped.
    """
    if not helper_available() or all(cached_code(kernel) is not False for kernel in kernels):
        return None
    module, function = share.split(":")
    package_root = str(Path(__file__).resolve().parent.parent)  # where this ringfold is imported from
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, (package_root, os.environ.get("PYTHONPATH"))))}
    code = f"import ringfold.workers as w; w._run_share({module!r}, {function!r}, {os.getpid()})"
    try:
        process = subprocess.Popen([sys.executable, "-c", code], env=env, stdin=subprocess.DEVNULL,
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    except OSError:
        return None
    return CompileHelper(process)


def _run_share(module: str, function: str, parent: int) -> None:
    """The helper process's entry point: follow the parent, then run the share."""
    _die_with_parent(parent)
    getattr(importlib.import_module(module), function)()
