"""A figure process started before the fold, so that matplotlib loads while the fold runs.

Importing matplotlib and drawing a first figure take 0.3-0.6 s each on the reference
2-core machine, about as long as the rest of a rod fold's command (numba's start-up, the
fold, the summary). ``ringfold fold`` therefore forks a copy
of itself before it folds: the copy imports the plotting layer and draws a small figure
to warm matplotlib's caches, then waits. When the fold is done, the command sends it the
result (pickled, through a pipe) and the copy draws the standard figures
(:func:`ringfold.plotting.save_figures`, itself split over two processes) while the
command writes its other outputs. The files are the same as when drawn in the command's
own process, which is what happens wherever forking is not safe (no ``os.fork``, or
another thread running) or the copy fails.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import select
import signal
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

__all__ = ["ANSWER_TIMEOUT", "FigureProcess", "figure_process"]

#: Seconds the command waits for the figure process's answer before it stops the process
#: and draws the figures itself (four figures take about a second; a 960-node fold a few).
ANSWER_TIMEOUT = 300.0


class FigureProcess:
    """A forked child waiting for one fold result to draw (see the module docstring)."""

    def __init__(self, pid: int, to_child: int, from_child: int):
        self._pid = pid
        self._to_child = to_child
        self._from_child = from_child
        self._done = False

    @classmethod
    def start(cls) -> FigureProcess | None:
        """Fork the child; ``None`` where that is not safe or not possible."""
        if not hasattr(os, "fork") or threading.active_count() != 1:
            return None
        job_read, job_write = os.pipe()
        answer_read, answer_write = os.pipe()
        sys.stdout.flush()
        sys.stderr.flush()
        try:
            pid = os.fork()
        except OSError:
            for fd in (job_read, job_write, answer_read, answer_write):
                os.close(fd)
            return None
        if pid == 0:  # the child: never returns
            code = 1
            try:
                os.close(job_write)
                os.close(answer_read)
                signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the command's; the child ends at EOF
                _serve(job_read, answer_write)
                code = 0
            finally:
                os._exit(code)
        os.close(job_read)
        os.close(answer_write)
        return cls(pid, job_write, answer_read)

    def draw(self, result, folder: Path, shape=None, timeout: float = ANSWER_TIMEOUT) -> dict[str, Path]:
        """The child's :func:`~ringfold.plotting.save_figures` of ``result`` into ``folder``
        (``shape``: the result's folded shape, if known; the child then needs no shape analysis).

        Raises :class:`RuntimeError` (the caller draws in its own process instead) when the
        child ended without drawing, or the message of the child's exception.
        """
        if self._done:
            raise RuntimeError("this figure process has already drawn")
        try:
            job = pickle.dumps((result, Path(folder), shape), protocol=pickle.HIGHEST_PROTOCOL)
        except (pickle.PicklingError, TypeError, AttributeError) as exc:
            self.close(stop=True)
            raise RuntimeError(f"could not hand the result to the figure process: {exc}") from None
        job_fd, answer_fd = self._to_child, self._from_child
        self._to_child = self._from_child = -1
        answer = None
        deadline = time.monotonic() + timeout
        try:
            sent = _write_all(job_fd, job, deadline)
            os.close(job_fd)  # tells the child the job is complete
            job_fd = -1
            if sent:
                answer = _read_all(answer_fd, deadline)
        except OSError as exc:
            raise RuntimeError(f"the figure process failed: {exc}") from None
        finally:
            for fd in (job_fd, answer_fd):
                if fd >= 0:
                    with contextlib.suppress(OSError):
                        os.close(fd)
            self.close(stop=answer is None)
        if answer is None:
            raise RuntimeError(f"the figure process gave no answer in {timeout:g} s")
        if not answer:
            raise RuntimeError("the figure process ended without drawing")
        status, payload = pickle.loads(answer)
        if status != "ok":
            raise RuntimeError(payload)
        return {name: Path(path) for name, path in payload.items()}

    def close(self, stop: bool | None = None) -> None:
        """Reap the child, stopping it first if ``stop`` (by default: if it was given no job,
        so it has drawn nothing)."""
        if self._done:
            return
        self._done = True
        if stop is None:
            stop = self._to_child >= 0
        for fd in (self._to_child, self._from_child):
            if fd >= 0:
                with contextlib.suppress(OSError):
                    os.close(fd)
        self._to_child = self._from_child = -1
        with contextlib.suppress(ChildProcessError, OSError):
            if stop:
                os.kill(self._pid, signal.SIGKILL)
            os.waitpid(self._pid, 0)


def _write_all(fd: int, data: bytes, deadline: float) -> bool:
    """Write ``data`` to the pipe ``fd``; ``False`` if the reader has not taken it all by ``deadline``
    (``time.monotonic``)."""
    view = memoryview(data)
    while view:
        left = deadline - time.monotonic()
        if left <= 0.0 or not select.select([], [fd], [], left)[1]:
            return False
        view = view[os.write(fd, view[:select.PIPE_BUF]):]
    return True


def _read_all(fd: int, deadline: float) -> bytes | None:
    """Everything written to ``fd`` until its writer closes it, or ``None`` if that takes past
    ``deadline`` (``time.monotonic``)."""
    chunks = []
    while True:
        left = deadline - time.monotonic()
        if left <= 0.0 or not select.select([fd], [], [], left)[0]:
            return None
        chunk = os.read(fd, 1 << 16)
        if not chunk:
            return b"".join(chunks)
        chunks.append(chunk)


def _serve(job_fd: int, answer_fd: int) -> None:
    """The child's work: load and warm matplotlib, wait for the job, draw, answer."""
    from ..plotting import save_figures
    from ..plotting.fold import warm_up

    warm_up(stop=lambda: bool(select.select([job_fd], [], [], 0.0)[0]))  # until the job arrives
    with os.fdopen(job_fd, "rb") as pipe:
        job = pipe.read()
    if not job:  # the command ended or needs no figures
        return
    try:
        result, folder, shape = pickle.loads(job)
        drawn = save_figures(result, folder, processes=2, shape=shape)
        answer = ("ok", {name: str(path) for name, path in drawn.items()})
    except Exception as exc:  # reported to the command, which draws in its own process  # noqa: BLE001
        answer = ("error", f"{type(exc).__name__}: {exc}")
    with os.fdopen(answer_fd, "wb") as pipe:
        pipe.write(pickle.dumps(answer, protocol=pickle.HIGHEST_PROTOCOL))


@contextlib.contextmanager
def figure_process(enabled: bool) -> Iterator[FigureProcess | None]:
    """A :class:`FigureProcess` (``None`` if not ``enabled`` or not possible), closed on leaving."""
    process = FigureProcess.start() if enabled else None
    try:
        yield process
    finally:
        if process is not None:
            process.close()
