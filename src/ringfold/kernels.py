"""The models' compiled kernels: whether numba's on-disk cache already holds their machine code.

The rod and full-ring models run numba kernels compiled on first use and cached on disk
(next to the sources, or under ``NUMBA_CACHE_DIR``). The first fold after installing, or
after a kernel's source changed, compiles them, which takes seconds; every later process
loads them from the cache. :func:`compile_notice` says so before the wait, and the folds'
own clocks (``FoldResult.wall_seconds``) never include it.

The prediction reads numba's cache index (numba decides when it loads). A first run
compiles in two processes where a second core is there (:func:`ringfold.workers.start_helper`): the model
hands a share of its kernels to a child process, which compiles them into the on-disk
cache while this process compiles the rest, then loads the child's share from the cache.
The machine code is the same (the same compiler, the same types), so the folds are too.
"""

from __future__ import annotations

import importlib

from .results import Model
from .workers import cached_code, helper_available

__all__ = ["COMPILE_SECONDS", "KERNEL_MODULES", "compile_notice", "uncompiled_modules"]

#: A first run's compile time with a helper process, as a fraction of one process's
#: (``benchmarks/bench_cli.py``, "first fold": 6.8-7.1 s against 10.8-11.3 s for the rod on 12-24).
HELPED_FRACTION = 0.6

#: The kernel modules each model runs (the full ring's contact kernels only with contact on), and
#: the shape analysis's pair search that a summary of the fold runs.
KERNEL_MODULES: dict[Model, tuple[str, ...]] = {
    Model.ROD: ("ringfold.rod._kernels", "ringfold.dense", "ringfold.pairs"),
    Model.DER: ("ringfold.der._kernels", "ringfold.banded", "ringfold.pairs"),
    Model.FE: (),
}
CONTACT_MODULES: tuple[str, ...] = ("ringfold.der.contact",)

#: Seconds to compile each module's kernels with an empty cache, measured on the reference
#: 2-core machine (``benchmarks/bench_cli.py``, "first fold"), rounded up.
COMPILE_SECONDS: dict[str, float] = {
    "ringfold.rod._kernels": 7.0,
    "ringfold.der._kernels": 5.0,
    "ringfold.der.contact": 15.0,
    "ringfold.dense": 3.0,
    "ringfold.banded": 2.0,
    "ringfold.pairs": 1.5,
}


def _has_cached_code(module: str) -> bool:
    """Whether numba's cache holds machine code of ``module``'s kernels for this source and this CPU.

    A module counts as compiled when one of its cached kernels has an index entry that
    numba would load: written for the current source (numba stamps its index with the
    source file; an edit makes every entry stale) and for this machine's target. Reading the index imports numba, which the fold needs anyway.
    """
    from numba.core.registry import CPUDispatcher

    kernels = [value for value in vars(importlib.import_module(module)).values()
               if isinstance(value, CPUDispatcher) and hasattr(getattr(value, "_cache", None), "_cache_file")]
    for kernel in kernels:
        cached = cached_code(kernel)
        if cached is None or cached:  # unreadable: say nothing rather than guess
            return True
    return not kernels


def uncompiled_modules(model: Model, contact: bool = False) -> list[str]:
    """The kernel modules of ``model`` (with its contact kernels if ``contact``) that a fold would compile."""
    modules = KERNEL_MODULES[Model(model)] + (CONTACT_MODULES if contact and Model(model) is Model.DER else ())
    return [module for module in modules if not _has_cached_code(module)]


def compile_notice(model: Model, contact: bool = False) -> str | None:
    """The line to print before a fold that will compile kernels, or ``None`` if the cache holds them."""
    modules = uncompiled_modules(model, contact)
    if not modules:
        return None
    seconds = sum(COMPILE_SECONDS.get(module, 10.0) for module in modules)
    if helper_available():
        seconds *= HELPED_FRACTION
    return (f"compiling the numerical kernels, once (about {seconds:.0f} s on a 2-core machine; later runs load "
            "them from the cache)")
