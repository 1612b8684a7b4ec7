"""The architecture contract: layers import downward only, and the rules about who imports what.

The contract is written once, as import-linter contracts in ``pyproject.toml``; these tests
run it on the package, show that it fails (naming the contract) when a module breaks it,
and check the two rules import-linter cannot express: no submodule imports the package's
own ``__init__``, and the public API re-exports nothing from private modules.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import grimp
import pytest

import ringfold

ROOT = Path(__file__).resolve().parents[2]
PYPROJECT = ROOT / "pyproject.toml"
SOURCE = Path(ringfold.__file__).parent


def _lint(config: Path, cwd: Path, pythonpath: Path | None = None) -> subprocess.CompletedProcess:
    env = None
    if pythonpath is not None:
        import os

        env = {**os.environ, "PYTHONPATH": str(pythonpath)}
    # the lint-imports command, run by this interpreter
    command = "import sys; from importlinter.cli import lint_imports_command; sys.exit(lint_imports_command())"
    return subprocess.run([sys.executable, "-c", command, "--config", str(config), "--no-cache"],
                          cwd=cwd, env=env, capture_output=True, text=True, timeout=300)


def test_the_package_keeps_every_contract():
    run = _lint(PYPROJECT, ROOT)
    assert run.returncode == 0, run.stdout + run.stderr
    assert "0 broken" in run.stdout


#: One deliberate violation per contract: (file to append to, line, contract name it breaks).
VIOLATIONS = [
    ("geometry.py", "from . import fold as _upward", "ringfold layers import downward only"),
    ("rod/solve.py", "from ..der import model as _sibling", "the models never import each other"),
    ("analysis.py", "import matplotlib as _mpl", "matplotlib only under ringfold.plotting"),
    ("sweep/runner.py", "import distributed as _dask", "Dask only in ringfold.sweep.backend"),
    ("report/table.py", "import plotly as _plotly", "plotly only in ringfold.report.html and ringfold.serve"),
    ("fold.py", "import click as _click", "click only in the command line"),
]


@pytest.mark.slow
def test_a_deliberate_violation_of_each_contract_fails_naming_it(tmp_path):
    """A copy of the package with one bad import per contract: lint-imports fails on each, by name."""
    copy = tmp_path / "src" / "ringfold"
    shutil.copytree(SOURCE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    for relative, line, _ in VIOLATIONS:
        with (copy / relative).open("a") as fh:
            fh.write(f"\n{line}  # deliberate violation (test)\n")
    run = _lint(PYPROJECT, tmp_path, pythonpath=tmp_path / "src")
    report = run.stdout + run.stderr
    assert str(tmp_path) in _imported_from(tmp_path / "src"), "the copy, not the installed package, was checked"
    assert run.returncode != 0, report
    assert f"{len(VIOLATIONS)} broken" in report, report
    for relative, line, contract in VIOLATIONS:
        assert f"{contract} BROKEN" in report, f"{contract!r} not reported broken:\n{report}"


def _imported_from(pythonpath: Path) -> str:
    import os

    env = {**os.environ, "PYTHONPATH": str(pythonpath)}
    # where the package is found, without executing it (the copy has deliberate import cycles)
    code = "import importlib.util; print(importlib.util.find_spec('ringfold').origin)"
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True).stdout


def test_no_submodule_imports_the_package_root():
    """``from ringfold import x`` inside the package reaches upward to ``__init__`` (which imports
    almost everything): the version lives in ``ringfold._version`` for that reason."""
    graph = grimp.build_graph("ringfold")
    importers = sorted(m for m in graph.find_modules_that_directly_import("ringfold"))
    assert importers == [], f"modules importing the package root: {importers}"


def test_the_public_api_exports_nothing_private():
    """``ringfold`` exports names from public modules only (its table of lazily loaded names),
    each listed in ``__all__`` and each resolving to an object defined where the table says."""
    import importlib
    import types

    sources = set(ringfold._EXPORTS.values())
    private = [m for m in sources if any(part.startswith("_") for part in m.split("."))]
    assert sources and not private, f"re-exported from private modules: {private}"
    assert sorted([*ringfold._EXPORTS, "__version__"]) == sorted(ringfold.__all__)
    for name in ringfold.__all__:
        assert hasattr(ringfold, name), f"ringfold.__all__ lists {name}, which it does not define"
        value = getattr(ringfold, name)
        assert not isinstance(value, types.ModuleType), f"ringfold.{name} is a module, not the public {name}"
        if name != "__version__":
            assert getattr(importlib.import_module(f"ringfold.{ringfold._EXPORTS[name]}"), name) is value
    # what a user needs to choose and configure every model
    for name in ("RodOptions", "DEROptions", "FEOptions", "ContinuationSettings", "Model", "fold", "summarize"):
        assert name in ringfold.__all__


def test_importing_the_package_and_the_command_line_loads_no_numerics():
    """``import ringfold`` and the command line's module tree import neither numpy, scipy nor
    numba (names load on first use), so ``ringfold --help`` answers at once; the first public
    name used loads them."""
    code = ("import sys, ringfold, ringfold.cli, ringfold.fe; "
            "print(sorted(m for m in ('numpy', 'scipy', 'numba') if m in sys.modules)); "
            "ringfold.PolygonRing; print('numpy' in sys.modules)")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60)
    assert run.stdout.split("\n")[:2] == ["[]", "True"], run.stdout


def test_the_result_types_and_the_plotting_layer_import_without_numba():
    """The fold command's figure process imports the plotting layer and unpickles a result
    while the fold runs: neither needs the compiled kernels, so neither imports numba
    (0.3-0.6 s); the engine imports its kernels (ringfold.dense) when it first solves."""
    code = ("import sys, pickle, ringfold.results, ringfold.continuation, ringfold.plotting; "
            "print('numba' in sys.modules, 'ringfold.dense' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
    assert out.stdout.split() == ["False", "False"]
