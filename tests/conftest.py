"""Shared fixtures: folds are cached per session so each ring is solved once.

Shared helpers that tests import live in :mod:`tests.support`; the invariant checker every
path is run through is :func:`ringfold.testing.check_path_invariants`. The hooks at the end
print the hostile-input tally (:mod:`tests.hostile.tally`), also when pytest-xdist runs the
tests in several processes.
"""

from __future__ import annotations

import collections
import os
import subprocess
import sys
import threading

if os.environ.get("PYTEST_XDIST_WORKER"):
    # one BLAS thread per test process: two processes on two cores, each with a BLAS
    # thread pool of two, slowed the banded factorisations of a contact fold five times
    from ringfold.workers import ONE_THREAD_VARIABLES  # imports no numerics

    for _var in ONE_THREAD_VARIABLES:
        os.environ.setdefault(_var, "1")

import pytest

from ringfold import CircleRing, PolygonRing, fold, summarize
from ringfold.testing import check_path_invariants

from .hostile.tally import _TALLY


@pytest.fixture(scope="session")
def folded():
    """``folded(sides, c, **kw)`` -> (result, summary), cached; ``sides=None`` is the circle.

    Every path it makes passes :func:`ringfold.testing.check_path_invariants`.
    """
    cache = {}

    def get(sides, curvature=0.0, **kwargs):
        key = (sides, curvature, tuple(sorted(kwargs.items())))
        if key not in cache:
            ring = CircleRing() if sides is None else PolygonRing(sides, curvature)
            result = fold(ring, **kwargs)
            check_path_invariants(result)
            cache[key] = (result, summarize(result))
        return cache[key]

    return get


# --- the hostile-input tally (tests/hostile/tally.py), summed over pytest-xdist's workers ----

def pytest_sessionfinish(session):
    """A worker hands its tally to the controlling process with its other output."""
    output = getattr(session.config, "workeroutput", None)
    if output is not None:
        output["hostile_tally"] = [[kind, outcome, n] for (kind, outcome), n in _TALLY.items()]


@pytest.hookimpl(optionalhook=True)
def pytest_testnodedown(node, error):
    """pytest-xdist: add a finished worker's tally to this process's."""
    for kind, outcome, n in getattr(node, "workeroutput", {}).get("hostile_tally", []):
        _TALLY[(kind, outcome)] += n


def pytest_terminal_summary(terminalreporter):
    """How many hostile inputs were tried and how they ended (the cases assert, one by one,
    that none ends in a traceback or a hang)."""
    if not _TALLY:
        return
    total = sum(_TALLY.values())
    by_kind = collections.Counter()
    by_outcome = collections.Counter()
    for (kind, outcome), n in _TALLY.items():
        by_kind[kind] += n
        by_outcome[outcome] += n
    terminalreporter.write_line(
        f"hostile inputs tried: {total} ({by_kind['cli']} command lines, {by_kind['api']} API calls): "
        f"{by_outcome['result']} results, {by_outcome['clear error']} clear errors, "
        f"{by_outcome['traceback']} tracebacks, {by_outcome['hang']} hangs")


# --- tests that need a process of their own (the ``alone`` marker) --------------------------

#: Set in the fresh process that runs an ``alone`` test, so that it runs there itself.
ALONE = "RINGFOLD_TEST_ALONE"


@pytest.hookimpl(tryfirst=True)
def pytest_pyfunc_call(pyfuncitem):
    """Run an ``alone`` test in a fresh pytest process when this one has other threads or
    is a pytest-xdist worker (whose threads and the other tests' child processes would
    make a test of forking and reaping skip or fail); the test passes when the fresh
    process reports it passed (a skip there is a failure here)."""
    if pyfuncitem.get_closest_marker("alone") is None or os.environ.get(ALONE):
        return None
    if threading.active_count() == 1 and not hasattr(pyfuncitem.config, "workerinput"):
        return None
    run = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", pyfuncitem.nodeid],
                         cwd=pyfuncitem.config.rootpath, env={**os.environ, ALONE: "1"},
                         capture_output=True, text=True, timeout=600)
    last = run.stdout.strip().splitlines()[-1] if run.stdout.strip() else ""
    assert run.returncode == 0 and last.startswith("1 passed"), \
        f"in a fresh process:\n{run.stdout[-4000:]}\n{run.stderr[-2000:]}"
    return True
