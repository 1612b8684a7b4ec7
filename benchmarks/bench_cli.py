"""Benchmark: what a user waits for at the command line, as whole processes.

Rows (each a fresh process, repeated; median and min printed):

- ``ringfold --help``, against the floor (``python -c pass``) and against importing the
  whole package eagerly (what every command paid before the names loaded on first use);
- ``ringfold fold --polygon 6 --json --no-figures`` with the kernel cache filled, against
  the floor of any numba program: a process that imports numpy and numba and calls one
  cached kernel (ending the normal way, and ending with ``os._exit`` as the command does);
  interleaved with the same command ending with the interpreter's teardown (``main()``
  instead of the console script's ``run()``: how it ended before);
- ``ringfold fold --polygon 6`` with its four figures, against the same fold without them
  and against the same command with the figures drawn in its own process after the fold
  (the figure process, forked before the fold, switched off: how it ran before);
- the first fold after installing: the same fold (without ``--json``, so that its
  announcement reaches stderr) with ``NUMBA_CACHE_DIR``
  pointed at an empty folder (the kernels compile; one run per repeat, each with a new
  folder), and whether the command announced the compile; interleaved with the same run
  compiling in one process (``RINGFOLD_COMPILE_PROCESSES=1``: no helper process, as before).

Every process runs single-threaded (the thread variables are set to 1), as in the other
benchmarks, and writes Python's bytecode caches (``PYTHONDONTWRITEBYTECODE`` is removed
from the environment, as in a user's shell: otherwise every run compiles the package's
modules from source). The script reports and never asserts; it exits 0.

    python benchmarks/bench_cli.py [--repeats 5] [--cold-repeats 1] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

THREADS = {var: "1" for var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}

EAGER_IMPORT = ("import ringfold.cli, ringfold.analysis, ringfold.fold, ringfold.io, ringfold.specs, ringfold.fe, "
                "ringfold.der.solve, ringfold.rod.solve")
NUMBA_FLOOR = """
import numpy, numba
@numba.njit(cache=True)
def kernel(x):
    return 2.0 * x
kernel(1.0)
"""
#: The numba floor ending without the interpreter's teardown, as the console script does.
NUMBA_FLOOR_QUICK_EXIT = NUMBA_FLOOR + "import os, sys; sys.stdout.flush(); os._exit(0)\n"
#: ``python -m ringfold.cli`` ending with the interpreter's teardown (``main`` without ``run``).
NORMAL_EXIT = "import sys; from ringfold.cli import main; sys.argv[0] = 'ringfold'; main()"
#: ``python -m ringfold.cli`` with the fold command's figure process switched off.
IN_PROCESS_FIGURES = ("import sys, ringfold.cli.figures as F; F.FigureProcess.start = classmethod(lambda cls: None); "
                      "from ringfold.cli import run; sys.argv[0] = 'ringfold'; run()")


def _timed(command: list[str], env: dict | None = None, cwd: str | None = None) -> tuple[float, subprocess.CompletedProcess]:
    t0 = time.perf_counter()
    environment = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    run = subprocess.run(command, env={**environment, **THREADS, **(env or {})}, cwd=cwd, capture_output=True,
                         text=True, timeout=600)
    return time.perf_counter() - t0, run


def _repeat(command, repeats, env=None, cwd=None) -> dict:
    times = []
    last = None
    for _ in range(repeats):
        seconds, last = _timed(command, env, cwd)
        times.append(seconds)
    return {"median": statistics.median(times), "min": min(times), "runs": times, "returncode": last.returncode,
            "stderr": last.stderr[-2000:]}


def _load() -> str:
    try:
        return " ".join(f"{v:.2f}" for v in os.getloadavg())
    except OSError:
        return "n/a"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--cold-repeats", type=int, default=1, help="first-run (empty cache) repeats")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    py = sys.executable
    ringfold = [py, "-m", "ringfold.cli"]
    work = Path(tempfile.mkdtemp(prefix="ringfold-bench-cli-"))
    floor_script = work / "numba_floor.py"
    floor_script.write_text(NUMBA_FLOOR)
    quick_floor_script = work / "numba_floor_quick_exit.py"
    quick_floor_script.write_text(NUMBA_FLOOR_QUICK_EXIT)
    rows: dict[str, dict] = {"load_before": _load()}
    try:
        _timed(ringfold + ["fold", "--polygon", "6", "--json", "--no-figures", "--out", str(work / "warm")])
        _timed([py, str(floor_script)])  # fill both caches
        rows["help"] = _repeat(ringfold + ["--help"], args.repeats)
        rows["python_floor"] = _repeat([py, "-c", "pass"], args.repeats)
        rows["eager_import"] = _repeat([py, "-c", EAGER_IMPORT], args.repeats)
        json_args = ["fold", "--polygon", "6", "--json", "--no-figures", "--out", str(work / "json")]
        runs_json = {"fold_json": [], "fold_json_normal_exit": []}
        for _ in range(args.repeats):  # interleaved
            runs_json["fold_json"].append(_timed(ringfold + json_args)[0])
            runs_json["fold_json_normal_exit"].append(_timed([py, "-c", NORMAL_EXIT] + json_args)[0])
        for name, times in runs_json.items():
            rows[name] = {"median": statistics.median(times), "min": min(times), "runs": times}
        rows["numba_floor"] = _repeat([py, str(floor_script)], args.repeats)
        rows["numba_floor_quick_exit"] = _repeat([py, str(quick_floor_script)], args.repeats)
        figures = ["fold", "--polygon", "6", "--quiet", "--out", str(work / "figures")]
        runs = {"fold_figures": [], "fold_figures_in_process": []}
        for _ in range(args.repeats):  # interleaved: the machine's drift hits both alike
            runs["fold_figures"].append(_timed(ringfold + figures)[0])
            runs["fold_figures_in_process"].append(_timed([py, "-c", IN_PROCESS_FIGURES] + figures)[0])
        for key, times in runs.items():
            rows[key] = {"median": statistics.median(times), "min": min(times), "runs": times}
        cold = {"first_fold": [], "first_fold_one_process": []}
        announced = []
        for k in range(args.cold_repeats):
            for key, processes in (("first_fold", {}), ("first_fold_one_process", {"RINGFOLD_COMPILE_PROCESSES": "1"})):
                cache = work / f"empty-cache-{k}"
                # without --json, which (like --quiet) keeps stderr silent, so the announcement shows
                seconds, run = _timed(ringfold + ["fold", "--polygon", "6", "--no-figures", "--out",
                                                  str(work / f"cold-{k}")], env={"NUMBA_CACHE_DIR": str(cache), **processes})
                cold[key].append(seconds)
                announced.append("compiling the numerical kernels" in run.stderr)
                shutil.rmtree(cache, ignore_errors=True)
        for key, times in cold.items():
            rows[key] = {"median": statistics.median(times), "min": min(times), "runs": times}
        rows["first_fold"]["announced"] = all(announced)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    rows["load_after"] = _load()

    def line(label, row, baseline=None, baseline_label="", target=None):
        ratio = f"{row['median'] / baseline['median']:6.2f}x of {baseline_label}" if baseline else ""
        goal = f"target <= {target:g} s: {'met' if row['median'] <= target else 'not met'}" if target else ""
        print(f"{label:44s} {row['median']:7.3f} {row['min']:7.3f}   {ratio:32s} {goal}")

    print(f"ringfold command-line benchmark, {args.repeats} runs each (seconds, wall clock, whole processes)")
    print(f"load average before {rows['load_before']}, after {rows['load_after']}")
    print(f"{'':44s} {'median':>7s} {'min':>7s}")
    line("python -c pass (floor)", rows["python_floor"])
    line("eager import of the package (before)", rows["eager_import"])
    line("ringfold --help", rows["help"], rows["eager_import"], "eager import", 0.3)
    line("numba floor: numpy + numba + 1 cached kernel", rows["numba_floor"])
    line("  the same, ending with os._exit", rows["numba_floor_quick_exit"])
    line("ringfold fold --polygon 6 --json --no-figures", rows["fold_json"], rows["numba_floor_quick_exit"],
         "numba floor (os._exit)", 0.6)
    line("  the same, ending with the teardown (before)", rows["fold_json_normal_exit"], rows["numba_floor"],
         "numba floor")
    line("  quick exit against the teardown", rows["fold_json"], rows["fold_json_normal_exit"], "teardown")
    line("fold, figures drawn after it, in process (before)", rows["fold_figures_in_process"], rows["fold_json"],
         "without figures")
    line("ringfold fold --polygon 6 (four figures)", rows["fold_figures"], rows["fold_json"], "without figures", 1.5)
    line("  the same, against figures drawn in process", rows["fold_figures"], rows["fold_figures_in_process"],
         "in process")
    line("first fold, empty kernel cache", rows["first_fold"], rows["fold_json"], "warm cache", 5.0)
    line("  the same, compiling in one process (before)", rows["first_fold_one_process"])
    line("  first fold against one process", rows["first_fold"], rows["first_fold_one_process"], "one process")
    print(f"{'':44s} the first fold announced its compile: {'yes' if rows['first_fold']['announced'] else 'NO'}")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
