"""The hostile-input corpus: every bad input the reliability review found, as data.

Each command-line case is ``(name, args, exit code, words)``: the command must end with
that exit status and its message must contain ``words`` (the option or field named, or
what is allowed). ``{tmp}`` in an argument is the case's own folder, prepared by
:func:`prepare`. :func:`run_cli` runs one command in this process and classifies how it
ended (a result, a clear error, a traceback), which the tests tally.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from click.testing import CliRunner

from ringfold.cli import main

from .tally import Hang, tally, time_bound

STADIUM = {"name": "stadium", "pieces": [{"arc": {"radius": 100, "angle": 90}}, {"line": {"length": 150}},
                                         {"arc": {"radius": 100, "angle": 180}}, {"line": {"length": 150}},
                                         {"arc": {"radius": 100, "angle": 90}}]}


def _ring(**changes) -> str:
    return json.dumps({**STADIUM, **changes})


#: ring files by name: (JSON text or bytes, words the error must contain)
RING_FILES = {
    "symmetric-string": (_ring(symmetric="false"), "symmetric"),
    "wrongly-symmetric": (json.dumps({"pieces": [{"arc": {"radius": 100, "angle": 180}}, {"line": {"length": 150}},
                                                 {"arc": {"radius": 100, "angle": 180}}, {"line": {"length": 150}}],
                                      "symmetric": True}), "declared symmetric but is not"),
    "one-loading-point": (_ring(loading=[{"at": 0.0, "sense": -1}]), "loading"),
    "same-loading-points": (_ring(loading=[{"at": 0.2, "sense": -1}, {"at": 0.2, "sense": -1}]), "same place"),
    "at-beyond-one": (_ring(loading=[{"at": 1.5, "sense": -1}, {"at": 0.5, "sense": -1}]), "loading[0].at"),
    "sense-fraction": (_ring(loading=[{"at": 0.0, "sense": 1.5}, {"at": 0.5, "sense": -1}]), "loading[0].sense"),
    "huge-arc": (json.dumps({"pieces": [{"arc": {"radius": 100, "angle": 36000}}]}), "pieces[0].arc.angle"),
    "absurd-arc": (json.dumps({"pieces": [{"arc": {"radius": 100, "angle": 1e20}}]}), "pieces[0].arc.angle"),
    "empty-loading": (_ring(loading=[]), "loading"),
    "not-closed": (json.dumps({"pieces": [{"arc": {"radius": 100, "angle": 270}}, {"line": {"length": 50}}]}),
                   "total turning"),
    "unknown-piece": (json.dumps({"pieces": [{"spiral": {}}]}), "pieces[0]"),
    "deeply-nested": ("[" * 100_000 + "]" * 100_000, "nested too deeply"),
    "bad-utf8": (b"\xff\xfe{\"pieces\": []}", "UTF-8"),
    "not-json": ("{pieces: 1", "not valid JSON"),
    "top-level-list": ("[1, 2]", "must be of type object"),
    "4000-arcs": (json.dumps({"pieces": [{"arc": {"radius": 10, "angle": 0.09}}] * 4000}), "pieces"),
    "negative-radius": (json.dumps({"pieces": [{"arc": {"radius": -100, "angle": 360}}]}), "radius"),
    "R0-string": (_ring(R0="200"), "R0"),
    "huge-name": (_ring(name="x" * 300), "name"),
}

#: study files by name: (suffix, text or bytes, words)
STUDY_FILES = {
    "yaml-bomb": (".yaml", "a: &a [lol, lol, lol, lol, lol, lol, lol, lol, lol]\n"
                           "b: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a]\nc: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b]\n"
                           "d: &d [*c, *c, *c, *c, *c, *c, *c, *c, *c]\ntitle: *d\nrings: [{polygon: 6}]\n", "alias"),
    "label-not-string": (".toml", "[[rings]]\npolygon = 6\nlabel = 3\n", "label"),
    "nodes-string": (".toml", 'nodes_per_layer = "abc"\n[[rings]]\npolygon = 6\n', "nodes_per_layer"),
    "nodes-fraction": (".toml", "nodes_per_layer = 12.9\n[[rings]]\npolygon = 6\n", "nodes_per_layer"),
    "bad-utf8": (".toml", b"name = \"\xff\"\n[[rings]]\npolygon = 6\n", "UTF-8"),
    "long-name": (".toml", f'name = "{"n" * 300}"\n[[rings]]\npolygon = 6\n', "study name"),
    "nul-name": (".toml", 'name = "a\\u0000b"\n[[rings]]\npolygon = 6\n', "study name"),
    "deep-toml": (".toml", "a = " + "[" * 5000 + "]" * 5000 + "\n", "nested too deeply"),
    "deep-yaml": (".yaml", "[" * 5000 + "]" * 5000 + "\n", "nested too deeply"),
    "no-rings": (".toml", 'name = "x"\n', "rings"),
    "curvatures-dict": (".toml", "[[rings]]\npolygon = 6\ncurvatures = {a = 1}\n", "curvatures"),
    "unknown-key": (".toml", "colour = 1\n[[rings]]\npolygon = 6\n", "unknown keys"),
    "bad-model": (".toml", 'models = ["fem"]\n[[rings]]\npolygon = 6\n', "models"),
    "unslender": (".toml", "[section]\nthickness = 40\nheight = 40\n[[rings]]\npolygon = 6\n", "slender"),
}

#: command-line cases: (name, args, exit code, words)
CLI_CASES = [
    ("tiny corner radius", ["fold", "--corner-radius", "2e-15"], 2, "--corner-radius"),
    ("absurd R0", ["fold", "--R0", "1e308"], 2, "--R0"),
    ("corner below the thickness", ["fold", "--corner-radius", "0.2"], 2, "rc >= t"),
    ("corner that failed the path", ["fold", "--corner-radius", "2e-9"], 2, "--corner-radius"),
    ("huge thickness", ["fold", "--thickness", "1e308"], 2, "--thickness"),
    ("tiny thickness", ["fold", "--thickness", "1e-300"], 2, "--thickness"),
    ("sheet, not a rod", ["fold", "--thickness", "500", "--height", "0.0005"], 2, "slender"),
    ("plate aspect", ["fold", "--thickness", "0.01"], 2, "plate"),
    ("nan curvature", ["fold", "--curvature", "nan"], 2, "curvature"),
    ("inf modulus", ["fold", "--E", "inf"], 2, "--E"),
    ("nan Poisson ratio", ["fold", "--nu", "nan"], 2, "--nu nan"),
    ("three layers", ["fold", "--layers", "3", "--model", "der"], 2, "--layers"),
    ("1000-gon rod", ["fold", "--polygon", "1000"], 2, "would take about"),
    ("20000 nodes", ["fold", "--model", "der", "--nodes", "20000"], 2, "would take about"),
    ("curvature of a circle", ["fold", "--circle", "--curvature", "1"], 2, "--curvature does not apply"),
    ("polygon of the eight", ["fold", "--eight", "--polygon", "4"], 2, "--polygon does not apply"),
    ("R0 of a ring file", ["fold", "--ring-file", "{tmp}/stadium.json", "--R0", "100", "--model", "der"], 2,
     "--R0 does not apply"),
    ("layers of a ring file", ["fold", "--ring-file", "{tmp}/stadium.json", "--layers", "2", "--model", "der"], 2,
     "--layers does not apply"),
    ("nodes without der", ["fold", "--nodes", "100"], 2, "--model der"),
    ("odd polygon rod", ["fold", "--polygon", "5"], 2, "even number of sides"),
    ("out under a file", ["fold", "--out", "{tmp}/afile/sub"], 2, "not a writable folder"),
    ("out empty", ["fold", "--out", ""], 2, "--out"),
    ("out in /proc", ["fold", "--out", "/proc/ringfold-cannot-be-here"], 2, "not a writable folder"),
    ("polygon zero", ["range", "--polygon", "0"], 2, "sides"),
    ("fe timeout negative", ["fe", "run", "--timeout", "-1", "--out", "{tmp}/fe"], 2, "--timeout"),
    ("fe timeout nan", ["fe", "run", "--timeout", "nan", "--out", "{tmp}/fe"], 2, "--timeout"),
    ("fe element size zero", ["fe", "export", "--element-size", "0", "--torsion-calibration", "none",
                              "--out", "{tmp}/x.inp"], 2, "element_size"),
    ("sweep of 1e12 designs", ["sweep", "--curvature", "admissible:1000000000000", "--serial", "--out", "{tmp}/s.nc"],
     2, "admissible count"),
    ("random 1e12", ["sweep", "--random", "1e12", "--serial", "--out", "{tmp}/s.nc"], 2, "--random"),
    ("random huge", ["sweep", "--random", "100000000000", "--serial", "--out", "{tmp}/s.nc"], 2, "--random"),
    ("scheduler not an address", ["sweep", "--scheduler", "notanaddress", "--out", "{tmp}/s.nc"], 2, "--scheduler"),
    ("scheduler that does not answer", ["sweep", "--scheduler", "tcp://127.0.0.1:1", "--curvature", "0", "--quiet",
                                        "--out", "{tmp}/sch.nc"], 1, "no Dask scheduler answered"),
    ("fe calibration with a failing ccx", ["fe", "export", "--ccx", "/bin/false", "--out", "{tmp}/x.inp"], 1,
     "torsion calibration"),
    ("space file not a mapping", ["sweep", "--space", "{tmp}/space.json", "--out", "{tmp}/s.nc"], 2, "mapping"),
    ("space file nested", ["sweep", "--space", "{tmp}/deep.json", "--out", "{tmp}/s.nc"], 2, "nested too deeply"),
    ("linspace of a string", ["sweep", "--aspect", "a:b:c", "--serial", "--out", "{tmp}/s.nc"], 2, ""),
    ("design map of a text file", ["design-map", "{tmp}/notes.txt"], 2, "not a sweep store"),
    ("inverse absurd aspect", ["inverse", "--aspect", "1e308"], 2, "outside the allowed range"),
    ("inverse three layers", ["inverse", "--layers", "3"], 2, "--layers"),
    ("study without name", ["study"], 2, "NAME"),
    ("study nodes too few", ["study", "hexagon", "--nodes", "5"], 2, "--nodes"),
    ("study workers zero", ["study", "hexagon", "--workers", "0"], 2, "--workers"),
    ("export frames one", ["export", "{tmp}", "--frames", "1"], 2, "--frames"),
    ("export a pickle", ["export", "{tmp}/evil.pkl", "--out", "{tmp}/export"], 2, "not a stored fold"),
]
CLI_CASES += [(f"ring file: {name}", ["fold", "--ring-file", f"{{tmp}}/ring-{name}.json", "--model", "der",
                                      "--out", "{tmp}/o"], 2, words)
              for name, (_, words) in RING_FILES.items()]
CLI_CASES += [(f"study file: {name}", ["study", "--spec", f"{{tmp}}/study-{name}{suffix}", "--out", "{tmp}/st"], 2, words)
              for name, (suffix, _, words) in STUDY_FILES.items()]


def prepare(folder: Path) -> Path:
    """Write the files the cases refer to into ``folder``."""
    (folder / "stadium.json").write_text(json.dumps(STADIUM))
    (folder / "afile").write_text("a file, not a folder")
    (folder / "notes.txt").write_text("not a NetCDF store\n")
    (folder / "space.json").write_text('["grid"]')
    (folder / "deep.json").write_text("[" * 100_000 + "]" * 100_000)
    (folder / "evil.pkl").write_bytes(b"\x80\x04not really a pickle")
    for name, (content, _) in RING_FILES.items():
        path = folder / f"ring-{name}.json"
        path.write_bytes(content) if isinstance(content, bytes) else path.write_text(content)
    for name, (suffix, content, _) in STUDY_FILES.items():
        path = folder / f"study-{name}{suffix}"
        path.write_bytes(content) if isinstance(content, bytes) else path.write_text(content)
    return folder


def run_cli(args: list[str], *, seconds: float = 60.0, kind: str = "cli"):
    """Run ``ringfold ARGS`` in this process: ``(exit code, output, outcome)``.

    ``outcome`` is ``"result"`` (exit 0 or 1 without an exception), ``"clear error"``
    (exit 2: a usage error with a message, or a :class:`click.ClickException`), or
    ``"traceback"`` (an exception escaped the command); a run past ``seconds`` is a
    :class:`~tests.hostile.conftest.Hang`.
    """
    runner = CliRunner()
    try:
        with time_bound(seconds):
            res = runner.invoke(main, args, catch_exceptions=True, env={"COLUMNS": "200"})
    except Hang:
        tally(kind, "hang")
        raise
    escaped = res.exception is not None and not isinstance(res.exception, SystemExit)
    if escaped:
        outcome = "traceback"
    elif res.exit_code == 2 or (res.exit_code == 1 and "\nError: " in "\n" + res.output):
        outcome = "clear error"
    else:
        outcome = "result"
    tally(kind, outcome)
    return res.exit_code, res.output + (f"\n{type(res.exception).__name__}: {res.exception}" if escaped else ""), \
        outcome


def files_under(folder: Path) -> set[str]:
    """Every file below ``folder`` (relative paths), to check what a command wrote."""
    return {str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file()} if folder.exists() else set()


def cwd(path: Path):
    """``os.chdir`` as a context manager."""
    import contextlib

    @contextlib.contextmanager
    def change():
        old = os.getcwd()
        os.chdir(path)
        try:
            yield
        finally:
            os.chdir(old)

    return change()
