"""The time bound of each hostile case and the tally of what the cases ended in.

Every case goes through :func:`tally`: the kind of input and what it ended in (a result,
a clear error, a traceback or a hang); ``tests/conftest.py`` prints the counts at the end
of the session (``hostile inputs tried: ...``), summed over pytest-xdist's workers.
"""

from __future__ import annotations

import collections
import contextlib
import signal

_TALLY: collections.Counter = collections.Counter()


class Hang(Exception):
    """A case ran past its time bound."""


@contextlib.contextmanager
def time_bound(seconds: float):
    """Fail a case that runs longer than ``seconds`` (SIGALRM; the suite runs in the main thread)."""
    def alarm(signum, frame):
        raise Hang(f"no answer within {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def tally(kind: str, outcome: str) -> None:
    """Count one input: ``kind`` is ``"cli"`` or ``"api"``, ``outcome`` one of ``result``,
    ``clear error``, ``traceback``, ``hang``."""
    _TALLY[(kind, outcome)] += 1


