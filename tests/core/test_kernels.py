"""The first-run notice: whether numba's cache holds a module's kernels, read from its index."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

from ringfold import Model
from ringfold import kernels, workers


@pytest.fixture
def kernel_module(tmp_path, monkeypatch):
    """A tiny module with one cached numba kernel, importable as ``tiny_kernels``."""
    source = tmp_path / "tiny_kernels.py"
    source.write_text(textwrap.dedent("""
        import numba

        @numba.njit(cache=True)
        def twice(x):
            return 2.0 * x

        def share():
            twice(1.0)

        def slow_share():
            import time
            time.sleep(60)
    """))
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    yield source
    sys.modules.pop("tiny_kernels", None)


def test_a_module_counts_as_compiled_only_after_its_kernel_ran_and_until_its_source_changes(kernel_module):
    assert not kernels._has_cached_code("tiny_kernels")
    import tiny_kernels

    assert tiny_kernels.twice(1.5) == 3.0
    assert kernels._has_cached_code("tiny_kernels")
    kernel_module.write_text(kernel_module.read_text() + "# edited\n")  # numba's index is now stale
    del sys.modules["tiny_kernels"]  # as in the next process, which imports the edited source
    assert not kernels._has_cached_code("tiny_kernels")


@pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason="the compile helper needs a second core")
def test_a_helper_process_compiles_a_share_into_the_cache_only_when_it_is_missing(kernel_module, monkeypatch):
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(kernel_module.parent), os.environ.get("PYTHONPATH", "")]))
    import tiny_kernels

    monkeypatch.setenv(workers.PROCESSES_VARIABLE, "1")
    assert workers.start_helper("tiny_kernels:share", [tiny_kernels.twice]) is None  # switched off
    monkeypatch.delenv(workers.PROCESSES_VARIABLE)
    stuck = workers.start_helper("tiny_kernels:slow_share", [tiny_kernels.twice])
    stuck.stop()  # what a fold that fails does with its helper: killed, not waited for
    assert stuck.process.returncode is not None and not stuck.join(timeout=1)
    helper = workers.start_helper("tiny_kernels:share", [tiny_kernels.twice])
    assert helper is not None and helper.join(timeout=120)
    assert workers.cached_code(tiny_kernels.twice)  # the helper's compile, in the cache this process reads
    assert workers.start_helper("tiny_kernels:share", [tiny_kernels.twice]) is None  # nothing left to compile
    assert tiny_kernels.twice(2.0) == 4.0
    assert tiny_kernels.twice.stats.cache_hits and not tiny_kernels.twice.stats.cache_misses  # loaded, not compiled


def test_every_model_kernel_module_has_a_compile_estimate():
    modules = {m for group in kernels.KERNEL_MODULES.values() for m in group} | set(kernels.CONTACT_MODULES)
    assert modules <= set(kernels.COMPILE_SECONDS)
    assert kernels.uncompiled_modules(Model.FE) == []


@pytest.mark.slow
def test_the_first_fold_says_it_compiles_and_keeps_its_json_clean(tmp_path):
    """With an empty kernel cache the command line announces the compile on stderr and reports
    its duration apart from the fold time; the next run, with the cache filled, says nothing
    about compiling; with --json (like --quiet) nothing but JSON is printed, and the fold's own
    clock excludes the compile."""
    import json

    def run(cache, *extra):
        env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / cache)}
        command = [sys.executable, "-m", "ringfold.cli", "fold", "--polygon", "6", "--no-figures",
                   "--out", str(tmp_path / "out"), *extra]
        done = subprocess.run(command, env=env, capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr
        return done

    first = run("cache")
    assert "compiling the numerical kernels, once" in first.stderr
    assert "compiled the kernels in about" in first.stderr
    assert "compil" not in run("cache").stderr
    quiet = run("other-cache", "--json")
    assert "compil" not in quiet.stderr
    summary = json.loads(quiet.stdout)
    assert 0 < summary["wall_seconds"] < 0.5  # the fold's clock excludes the compile (seconds; a warm fold takes 0.02)


_FIRST_FOLDS = """
import collections, json
from numba.core import event
from ringfold import Model, PolygonRing, fold
from ringfold.der import DEROptions
with event.install_recorder("numba:compile") as recorder:
    rod = fold(PolygonRing(6, -1.8))
    der = fold(PolygonRing(6, 0.0), model=Model.DER, options=DEROptions(nodes=60, contact=True))
counts = collections.Counter()
for _, e in recorder.buffer:
    function = getattr(e.data.get("dispatcher"), "py_func", None)
    if e.is_start and function is not None and function.__module__.startswith("ringfold"):
        counts[f"{function.__module__}.{function.__qualname__}"] += 1
paths = {name: {"theta": r.path.theta.tolist(), "moment": r.path.moment_bar.tolist(),
                "points": r.points[-1].ravel().tolist()} for name, r in (("rod", rod), ("der", der))}
print(json.dumps({"counts": counts, "paths": paths}))
"""

#: The kernels a first fold hands to its helper process: the rod's
#: (``ringfold.rod.solve._helper_share``) and the contact fold's
#: (``ringfold.der.solve._contact_helper_share``).
_HELPER_SHARES = {"ringfold.rod._kernels.quarter_chord", "ringfold.rod._kernels.quarter_residual",
                  "ringfold.rod._kernels.quarter_states_many", "ringfold.rod._kernels.segment_states",
                  "ringfold.rod._kernels.full_ring_images",
                  "ringfold.dense._bordered_lu", "ringfold.dense._lu_factor",
                  "ringfold.dense._lu_solve", "ringfold.dense.chord_update",
                  "ringfold.der.contact.contact_assemble", "ringfold.der.contact.motion_crosses",
                  "ringfold.der.contact.closing_fraction"}


@pytest.mark.slow
@pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason="the compile helper needs a second core")
def test_a_first_fold_compiles_each_kernel_once_alone_or_with_a_helper_and_folds_the_same(tmp_path):
    """With an empty cache, a rod fold and a full-ring fold with contact compile every
    ringfold kernel once: none again for a literal argument (numba compiles a callee once
    per distinct constant passed at a call site, half a second each) or for an array
    that is a view at one call and a copy at another (about 50 kernels are counted).
    With a helper process (the default on two cores) the folds' own process compiles none
    of the helper's share (it loads it from the cache the helper filled), and the folds
    are the same, bit for bit."""
    import json

    def first_folds(cache, **extra):
        env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / cache), **extra}
        if not extra:
            env.pop(workers.PROCESSES_VARIABLE, None)
        done = subprocess.run([sys.executable, "-c", _FIRST_FOLDS], env=env, capture_output=True, text=True,
                              timeout=600)
        assert done.returncode == 0, done.stderr
        return json.loads(done.stdout.strip().splitlines()[-1])

    alone = first_folds("alone", **{workers.PROCESSES_VARIABLE: "1"})
    assert len(alone["counts"]) > 30  # the recorder saw the kernels compile
    assert {name: n for name, n in alone["counts"].items() if n > 1} == {}
    assert _HELPER_SHARES <= set(alone["counts"])
    helped = first_folds("helped")
    assert not _HELPER_SHARES & set(helped["counts"])
    assert {"ringfold.rod._kernels.quarter_system", "ringfold.pairs._close_pairs",
            "ringfold.der._kernels.assemble"} <= set(helped["counts"])
    assert helped["paths"] == alone["paths"]
