"""Helpers of the designer's tests: the command line's answers, exact comparisons, a server process.

``ringfold fold`` is the reference: :func:`cli_fold` runs it in a subprocess (``--json``
and its ``curves.csv``) for the design the server or the page folded, in the same mm and
GPa, so a test compares the designer with what a user of the command line gets.
"""

from __future__ import annotations

import csv
import json
import math
import re
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

import numpy as np

#: The command line, run by this interpreter.
RINGFOLD = [sys.executable, "-m", "ringfold.cli"]

#: Relative agreement with ``ringfold fold``: the same code folds the same specifications,
#: so the numbers agree to round-off; 1e-9 leaves room for a different summation order in
#: threaded BLAS, far below any physical difference (the rod model's own error is ~1e-5).
RTOL = 1e-9

#: The CLI's curves.csv prints 10 significant digits (``%.10g``): a relative error of at
#: most 5e-10, inside RTOL.
CSV_RTOL = RTOL

#: The README's stadium ring file (symmetric: the rod model applies).
STADIUM = {"name": "stadium", "R0": 200,
           "pieces": [{"arc": {"radius": 100, "angle": 90}}, {"line": {"length": 150}},
                      {"arc": {"radius": 100, "angle": 180}}, {"line": {"length": 150}},
                      {"arc": {"radius": 100, "angle": 90}}],
           "loading": [{"at": 0.0, "sense": -1}, {"at": 0.5, "sense": -1}],
           "symmetric": True}

#: A ring file whose arc turns beyond a full turn (the schema refuses it).
BAD_RING_FILE = {"pieces": [{"arc": {"radius": 100, "angle": 36000}}]}


def cli_arguments(design: dict) -> list[str]:
    """``ringfold fold`` options for a designer design (polygons and circles; mm, GPa)."""
    args = []
    if design.get("family", "polygon") == "circle":
        args.append("--circle")
    else:
        args += ["--polygon", str(design.get("sides", 6)), "--curvature", repr(float(design.get("curvature", 0.0))),
                 "--corner-radius", repr(float(design.get("corner_radius", 5.0))),
                 "--size", design.get("size", "source"), "--layers", str(design.get("layers", 1))]
    for key, flag in (("R0", "--R0"), ("thickness", "--thickness"), ("height", "--height"), ("E", "--E"),
                      ("nu", "--nu")):
        if key in design:
            args += [flag, repr(float(design[key]))]
    return args


def cli_fold(design: dict, out: Path, extra: tuple[str, ...] = ()) -> tuple[dict, dict]:
    """``(summary, curves)`` of ``ringfold fold --json`` for ``design``; curves from its curves.csv."""
    run = subprocess.run([*RINGFOLD, "fold", *cli_arguments(design), *extra, "--json", "--no-figures",
                          "--out", str(out)], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    summary = json.loads(run.stdout)
    with (out / "curves.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    curves = {name: np.array([float(r[name]) for r in rows]) for name in ("theta", "moment_bar", "energy_bar")}
    return summary, curves


def assert_same(got, expected, rtol: float = RTOL, where: str = "") -> None:
    """``got == expected`` for nested JSON values, numbers to ``rtol`` (and 1e-12 absolute)."""
    if isinstance(expected, dict):
        assert isinstance(got, dict), f"{where}: {got!r} is not a mapping"
        assert set(got) == set(expected), f"{where}: keys differ: {sorted(set(got) ^ set(expected))}"
        for key in expected:
            assert_same(got[key], expected[key], rtol, f"{where}.{key}")
    elif isinstance(expected, list):
        assert isinstance(got, list) and len(got) == len(expected), f"{where}: {got!r} != {expected!r}"
        for k, (a, b) in enumerate(zip(got, expected, strict=True)):
            assert_same(a, b, rtol, f"{where}[{k}]")
    elif isinstance(expected, float) and not isinstance(expected, bool):
        assert isinstance(got, (int, float)) and not isinstance(got, bool), f"{where}: {got!r} is not a number"
        assert math.isclose(got, expected, rel_tol=rtol, abs_tol=1e-12), f"{where}: {got!r} != {expected!r}"
    else:
        assert got == expected, f"{where}: {got!r} != {expected!r}"


def without(mapping: dict, *keys: str) -> dict:
    """``mapping`` without ``keys`` (wall-clock times differ between two runs)."""
    return {k: v for k, v in mapping.items() if k not in keys}


class ServerProcess:
    """``ringfold serve --port 0`` in a subprocess: its address, waiting until warm, stopping it."""

    def __init__(self, *extra: str):
        # the log goes to an anonymous file: a pipe nobody reads could fill and block the server
        self._log = tempfile.TemporaryFile(mode="w+")
        self.process = subprocess.Popen([*RINGFOLD, "serve", "--port", "0", *extra], stdout=subprocess.PIPE,
                                        stderr=self._log, text=True)
        line = self.process.stdout.readline()
        match = re.search(r"(http://127\.0\.0\.1:\d+/)", line)
        if match is None:
            _, log = self.stop()
            raise RuntimeError(f"ringfold serve printed {line!r}; its log: {log}")
        self.url = match.group(1)

    def get_json(self, path: str) -> dict:
        with urllib.request.urlopen(self.url + path.lstrip("/"), timeout=30) as response:
            return json.loads(response.read())

    def wait_warm(self, timeout: float = 120.0) -> dict:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            status = self.get_json("/api/status")
            if status["warm"]:
                return status
            time.sleep(0.2)
        raise TimeoutError("the server's kernels did not warm up")

    def stop(self) -> tuple[int, str]:
        """SIGTERM (uvicorn shuts down gracefully, stopping the job workers): exit status and stderr.

        uvicorn re-raises the signal once it has shut down, so a clean stop exits by SIGTERM.
        """
        if self.process.poll() is None:
            self.process.terminate()
        try:
            self.process.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait(timeout=10)
        self.process.stdout.close()
        self._log.seek(0)
        log = self._log.read()
        self._log.close()
        return self.process.returncode, log
