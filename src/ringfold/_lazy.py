"""Packages whose public names load on first use (PEP 562).

``import ringfold`` and the command line's ``--help`` then pay for numpy, scipy and numba
only when a name that needs them is used. A package lists its public names with the
module (relative to the package) that defines each; :func:`lazy_package` returns the
module-level ``__getattr__`` and ``__dir__`` and makes those names win over submodules of
the same name (``ringfold.fold`` is the function, although a module ``ringfold.fold``
exists: the import system's binding of the submodule is dropped, ``sys.modules`` keeps it).
"""

from __future__ import annotations

import importlib
import sys
import types
from collections.abc import Callable, Mapping


def lazy_package(name: str, exports: Mapping[str, str]) -> tuple[Callable[[str], object], Callable[[], list[str]]]:
    """``(__getattr__, __dir__)`` for the package ``name`` exporting ``exports`` (public name -> module)."""
    package = sys.modules[name]

    def __getattr__(attribute: str):
        module = exports.get(attribute)
        if module is None:
            raise AttributeError(f"module {name!r} has no attribute {attribute!r}")
        value = getattr(importlib.import_module(f".{module}", name), attribute)
        package.__dict__[attribute] = value
        return value

    def __dir__() -> list[str]:
        return sorted(set(package.__dict__) | set(exports))

    class _LazyPackage(types.ModuleType):
        def __setattr__(self, attribute: str, value) -> None:
            if isinstance(value, types.ModuleType) and attribute in exports:
                return
            super().__setattr__(attribute, value)

    package.__class__ = _LazyPackage
    return __getattr__, __dir__
