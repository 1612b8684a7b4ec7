"""The models' compiled kernels: whether numba's on-disk cache already holds their machine code.

The rod and full-ring models run numba kernels compiled on first use and cached on disk
(next to the sources, or under ``NUMBA_CACHE_DIR``). The first fold after installing, or
after a kernel's source changed, compiles them, which takes seconds; every later process
loads them from the cache. :func:`compile_notice` says so before the wait, and the folds'
own clocks (``FoldResult.wall_seconds``) never include it.

Nothing here compiles anything: numba's cache index is read, so the answer is a prediction
(numba decides when it loads).
"""

from __future__ import annotations

import importlib

from .results import Model

__all__ = ["COMPILE_SECONDS", "KERNEL_MODULES", "compile_notice", "uncompiled_modules"]

#: The kernel modules each model runs (the full ring's contact kernels only with contact on).
KERNEL_MODULES: dict[Model, tuple[str, ...]] = {
    Model.ROD: ("ringfold.rod._kernels", "ringfold.continuation"),
    Model.DER: ("ringfold.der._kernels", "ringfold.banded"),
    Model.FE: (),
}
CONTACT_MODULES: tuple[str, ...] = ("ringfold.der.contact",)

#: Seconds to compile each module's kernels with an empty cache, measured on the reference
#: 2-core machine (``benchmarks/bench_cli.py``, "first fold"), rounded up.
COMPILE_SECONDS: dict[str, float] = {
    "ringfold.rod._kernels": 7.0,
    "ringfold.der._kernels": 5.0,
    "ringfold.der.contact": 15.0,
    "ringfold.continuation": 3.0,
    "ringfold.banded": 2.0,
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
        try:
            index = kernel._cache._cache_file._load_index()  # {} when missing or stale
            target = kernel.targetctx.codegen().magic_tuple()
        except Exception:  # a numba whose cache layout differs: say nothing rather than guess
            return True
        if any(key[1] == target for key in index):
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
    return (f"compiling the numerical kernels, once (about {seconds:.0f} s on a 2-core machine; later runs load "
            "them from the cache)")
