"""Benchmark of ``ringfold.fold`` against a plain ``scipy.integrate.solve_bvp`` baseline.

Run from the repository root (the package need not be installed)::

    PYTHONPATH=src python benchmarks/bench_fold.py [--quick] [--json PATH]

Measures, single-threaded (the thread variables are forced to 1 before numpy/numba load):

a. JIT warm-up: the first ``fold()`` in a fresh interpreter, once with the on-disk numba
   cache as it is (cache loading) and once with an empty cache directory
   (``NUMBA_CACHE_DIR`` pointed at a temporary directory: true compilation; the
   repository's cache is not touched);
b. one full fold of the straight hexagon ``PolygonRing(6, 0.0)`` at default accuracy, after
   warm-up, repeated: wall clock of the whole ``fold()`` call and ``result.wall_seconds``,
   with the default algorithm (chord corrector, quadratic predictor, compiled dense LU) and,
   in the same run, the original one (``ContinuationSettings(corrector="newton",
   predictor="tangent")``: full Newton with numpy linear algebra); plus a breakdown (calls of
   ``evaluate`` and of ``residual`` and the time spent in them), ``fold + summarize`` (with
   and without the passage search) and a floor estimate (path points x one ``evaluate`` and
   one ``residual`` each);
b2. accuracy of both algorithms: peak moment (Hermite-refined, ``summarize``) and
   ``U_bar(pi)`` against a refined fold (``max_lam_step = 0.005``, ``tolerance = 1e-12``);
c. the baseline (``baseline_solve_bvp.solve_baseline``: natural stepping, 64 steps,
   ``tol = 1e-6``) on the same ring, repeated;
d. one ``QuarterRodProblem.evaluate`` (residual + analytic Jacobian, compiled) against a
   pure-numpy forward-difference Jacobian of the same residual (``13 m + 1`` residual
   evaluations, one call per column, and all columns in one vectorized call);
e. agreement of both curves: ``max |M_base - M_ringfold| / max M_ringfold`` with ringfold
   interpolated at the baseline thetas (``np.interp``; cubic Hermite using the path
   derivatives; and exact, re-solved with ringfold's Newton at those thetas), and
   ``U_bar(pi)`` of both against ``8 pi^2 alpha / (L_ring / R0)`` (SPEC 6).

Timings are reported as minimum and median over the repeats (the machine may be shared).
The script reports; it asserts nothing about times and exits 0.
"""

from __future__ import annotations

import os

# single-threaded, before numpy / numba are imported anywhere
for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import datetime  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

HERE = Path(__file__).resolve().parent
SRC = HERE.parent / "src"
sys.path.insert(0, str(HERE))
try:
    import ringfold  # noqa: F401
except ImportError:  # not installed and no PYTHONPATH: use the source tree
    sys.path.insert(0, str(SRC))

import numpy as np  # noqa: E402
import scipy  # noqa: E402

import numba  # noqa: E402
from baseline_solve_bvp import fd_jacobian, quarter_residual_numpy, solve_baseline  # noqa: E402
from ringfold.dense import _bordered_lu  # noqa: E402
from ringfold.continuation import (ContinuationSettings, _solve_bordered,  # noqa: E402
                                   continue_branch, newton)
from ringfold.fold import fold  # noqa: E402
from ringfold.geometry import PolygonRing  # noqa: E402
from ringfold.rod.model import QuarterRodProblem  # noqa: E402
from ringfold.section import Material, Section, Stiffness  # noqa: E402

TARGET_FOLD_SECONDS = 0.015
TARGET_FOLD_SUMMARY_SECONDS = 0.020
TARGET_SPEEDUP = 20.0
RING = "PolygonRing(6, 0.0)"

_CHILD = r"""
import time
t0 = time.perf_counter()
import json
from ringfold.fold import fold
from ringfold.geometry import PolygonRing
t1 = time.perf_counter()
r1 = fold(PolygonRing(6, 0.0))
t2 = time.perf_counter()
r2 = fold(PolygonRing(6, 0.0))
t3 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "first_fold_s": t2 - t1, "first_wall_seconds": r1.wall_seconds,
                  "second_fold_s": t3 - t2, "status": r1.status.value}))
"""


def _stats(values) -> dict:
    values = [float(v) for v in values]
    return {"min": min(values), "median": statistics.median(values), "n": len(values), "all": values}


def _ms(st: dict) -> str:
    return f"{1e3 * st['min']:9.2f} {1e3 * st['median']:9.2f}"


# --------------------------------------------------------------------------------------
# (a) warm-up in a fresh interpreter
# --------------------------------------------------------------------------------------
def bench_warmup(repeats: int, cold: bool) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(SRC), env.get("PYTHONPATH", "")) if p)

    def run(extra_env: dict) -> dict:
        start = time.perf_counter()
        out = subprocess.run([sys.executable, "-c", _CHILD], env={**env, **extra_env}, capture_output=True,
                             text=True, check=True)
        data = json.loads(out.stdout.strip().splitlines()[-1])
        data["process_s"] = time.perf_counter() - start
        return data

    result = {}
    cached = [run({}) for _ in range(repeats)]
    result["cached"] = {k: _stats([c[k] for c in cached]) for k in
                        ("process_s", "import_s", "first_fold_s", "first_wall_seconds", "second_fold_s")}
    result["cached"]["status"] = cached[0]["status"]
    if cold:
        with tempfile.TemporaryDirectory(prefix="ringfold-numba-cache-") as tmp:
            c = run({"NUMBA_CACHE_DIR": tmp})
        result["cold"] = {k: c[k] for k in ("process_s", "import_s", "first_fold_s", "second_fold_s")}
    return result


# --------------------------------------------------------------------------------------
# (b) ringfold fold
# --------------------------------------------------------------------------------------
class _TimedProblem:
    """Wraps a problem to count ``evaluate`` calls and the time spent in them."""

    def __init__(self, problem):
        self.problem, self.calls, self.seconds = problem, 0, 0.0

        self.residual_calls, self.residual_seconds = 0, 0.0

    def evaluate(self, x, lam):
        t = time.perf_counter()
        ev = self.problem.evaluate(x, lam)
        self.seconds += time.perf_counter() - t
        self.calls += 1
        return ev

    def residual(self, x, lam):
        t = time.perf_counter()
        r = self.problem.residual(x, lam)
        self.residual_seconds += time.perf_counter() - t
        self.residual_calls += 1
        return r

    def chord_correct(self, *args):
        """The rod's compiled chord iterates; their residual calls and time count as ``residual``'s."""
        t = time.perf_counter()
        out = self.problem.chord_correct(*args)
        self.residual_seconds += time.perf_counter() - t
        self.residual_calls += out[4]
        return out


class _TimedNoResidual(_TimedProblem):
    """The same without ``residual`` (what the original algorithm sees)."""

    residual = None
    chord_correct = None


def bench_fold(ring, repeats: int, settings=None) -> tuple[dict, object]:
    """Fold timings with ``settings`` (None: the defaults), interleaved with nothing else."""
    kw = {} if settings is None else {"continuation": settings}
    t = time.perf_counter()
    result = fold(ring, **kw)  # in-process warm-up (loads the compiled kernels)
    first = time.perf_counter() - t
    walls, inner, cpu = [], [], []
    for _ in range(repeats):
        c = time.process_time()
        t = time.perf_counter()
        result = fold(ring, **kw)
        walls.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
        inner.append(result.wall_seconds)
    # breakdown: the same continuation as fold(), with a counting wrapper
    st = Stiffness(Section(), Material())
    problem = QuarterRodProblem(ring, st.alpha, st.beta)
    cont, rows = [], []
    wrapper = _TimedProblem if settings is None else _TimedNoResidual
    for _ in range(max(3, repeats // 4)):
        timed = wrapper(problem)
        t = time.perf_counter()
        branch = continue_branch(timed, problem.deployed_guess(), 0.0, math.pi, settings or ContinuationSettings())
        cont.append(time.perf_counter() - t)
        rows.append((timed.calls, timed.seconds, timed.residual_calls, timed.residual_seconds))
    i = int(np.argmin(cont))
    out = {
        "first_call_in_process_s": first,
        "fold_call_s": _stats(walls),
        "wall_seconds": _stats(inner),
        "fold_call_cpu_s": _stats(cpu),
        "status": result.status.value,
        "path_points": len(result.path),
        "special_points": len(result.special_points),
        "continuation_s": _stats(cont),
        "evaluations": rows[i][0],
        "evaluate_total_s": rows[i][1],
        "residual_evaluations": rows[i][2],
        "residual_total_s": rows[i][3],
        "corrector_iterations_mean": float(np.mean(branch.iterations)),
    }
    return out, result


def bench_fold_summarize(ring, repeats: int) -> dict:
    """``fold`` + ``summarize`` per design, as a sweep does (passages off) and as ``ringfold fold`` does."""
    from ringfold.analysis import summarize

    out = {}
    for label, kw in (("passages_false", {"passages": False}), ("passages_true", {})):
        summ, both = [], []
        for _ in range(repeats):
            t = time.perf_counter()
            r = fold(ring)
            t1 = time.perf_counter()
            summarize(r, **kw)
            t2 = time.perf_counter()
            summ.append(t2 - t1)
            both.append(t2 - t)
        out[label] = {"summarize_s": _stats(summ), "fold_plus_summarize_s": _stats(both)}
    return out


def accuracy(ring, fast_result, original_result) -> dict:
    """Peak moment and U_bar(pi) of both algorithms against a refined fold."""
    from ringfold.analysis import summarize

    refined = fold(ring, continuation=ContinuationSettings(max_lam_step=0.005, initial_step=0.005, tolerance=1e-12,
                                                           step_tolerance=1e-13))
    sr = summarize(refined, passages=False)
    out = {"refined": {"peak_moment_bar": sr.peak_moment, "theta_at_peak": sr.theta_at_peak,
                       "U_pi": sr.energy_at_pi, "path_points": len(refined.path)}}
    for label, res in (("default", fast_result), ("original", original_result)):
        s = summarize(res, passages=False)
        out[label] = {"peak_moment_bar": s.peak_moment, "theta_at_peak": s.theta_at_peak, "U_pi": s.energy_at_pi,
                      "peak_rel_err": (s.peak_moment - sr.peak_moment) / sr.peak_moment,
                      "theta_peak_err": s.theta_at_peak - sr.theta_at_peak,
                      "U_pi_rel_err": (s.energy_at_pi - sr.energy_at_pi) / sr.energy_at_pi}
    return out


# --------------------------------------------------------------------------------------
# (c) baseline
# --------------------------------------------------------------------------------------
def bench_baseline(ring, repeats: int, fd_too: bool) -> tuple[dict, object]:
    walls, cpu, res = [], [], None
    for _ in range(repeats):
        c = time.process_time()
        t = time.perf_counter()
        res = solve_baseline(ring)
        walls.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    out = {
        "jacobian": "analytic fun_jac and bc_jac",
        "call_s": _stats(walls),
        "call_cpu_s": _stats(cpu),
        "completed": res.completed,
        "failed_at": res.failed_at,
        "message": res.message,
        "solves": len(res.theta),
        "nodes_min": int(res.nodes.min()) if len(res.nodes) else 0,
        "nodes_max": int(res.nodes.max()) if len(res.nodes) else 0,
        "nfev": res.nfev,
        "njev": res.njev,
        "quaternion_norm_error_max": float(res.quaternion_norm_error.max()) if len(res.theta) else None,
    }
    if fd_too:
        t = time.perf_counter()
        fd = solve_baseline(ring, jacobian="fd")
        out["fd_jacobian"] = {"call_s": time.perf_counter() - t, "completed": fd.completed,
                              "failed_at": fd.failed_at, "nfev": fd.nfev,
                              "max_dM_vs_analytic": float(np.max(np.abs(fd.moment_bar - res.moment_bar)))
                              if fd.completed and res.completed else None}
    return out, res


# --------------------------------------------------------------------------------------
# (d) evaluate vs finite differences
# --------------------------------------------------------------------------------------
def _per_call(fn, calls: int, batches: int) -> dict:
    times = []
    for _ in range(batches):
        t = time.perf_counter()
        for _ in range(calls):
            fn()
        times.append((time.perf_counter() - t) / calls)
    return _stats(times)


def bench_evaluate(ring, fold_result, quick: bool) -> dict:
    st = Stiffness(Section(), Material())
    problem = QuarterRodProblem(ring, st.alpha, st.beta)
    # a point from the middle of the fold (non-trivial state), rebuilt from the stored states
    k = len(fold_result.path) // 2
    X = _segment_starts(fold_result, k)
    theta = float(fold_result.path.theta[k])
    ev = problem.evaluate(X, theta)
    R_np = quarter_residual_numpy(problem, X, theta)
    _, J_fd, Jt_fd = fd_jacobian(problem, X, theta)
    _, J_fdb, _ = fd_jacobian(problem, X, theta, batched=True)
    scale = np.max(np.abs(ev.jac_x))
    b = 3 if quick else 7
    out = {
        "size": problem.size,
        "rk4_steps": [int(n) for n in problem.nsteps],
        "evaluate_s": _per_call(lambda: problem.evaluate(X, theta), 100 if quick else 300, b),
        "residual_s": _per_call(lambda: problem.residual(X, theta), 300 if quick else 1000, b),
        "bordered_lu_compiled_s": _per_call(lambda: _bordered_lu(ev.jac_x, ev.jac_lam, ev.jac_x[0], 0.1),
                                            300 if quick else 1000, b),
        "bordered_solve_numpy_s": _per_call(lambda: _solve_bordered(ev.jac_x, ev.jac_lam, ev.jac_x[0], 0.1,
                                                                    ev.residual, 0.0), 300 if quick else 1000, b),
        "slogdet_numpy_s": _per_call(lambda: np.linalg.slogdet(ev.jac_x), 300 if quick else 1000, b),
        "numpy_residual_s": _per_call(lambda: quarter_residual_numpy(problem, X, theta), 3, b),
        "fd_jacobian_loop_s": _per_call(lambda: fd_jacobian(problem, X, theta), 1, b),
        "fd_jacobian_batched_s": _per_call(lambda: fd_jacobian(problem, X, theta, batched=True), 3, b),
        "residual_numpy_vs_kernel_max": float(np.max(np.abs(R_np - ev.residual))),
        "jacobian_fd_vs_analytic_rel": float(np.max(np.abs(J_fd - ev.jac_x)) / scale),
        "jacobian_fd_batched_vs_analytic_rel": float(np.max(np.abs(J_fdb - ev.jac_x)) / scale),
        "jac_theta_fd_vs_analytic": float(np.max(np.abs(Jt_fd - ev.jac_lam))),
        "at_theta": theta,
    }
    return out


def _segment_starts(fold_result, index: int) -> np.ndarray:
    """Shooting unknowns ``X`` (13 m) of path point ``index`` from the stored node states."""
    return np.asarray(fold_result.model_data["unknowns"][index]).copy()


# --------------------------------------------------------------------------------------
# (e) agreement
# --------------------------------------------------------------------------------------
def agreement(ring, fold_result, base) -> dict:
    from scipy.interpolate import CubicHermiteSpline

    p = fold_result.path
    peak = float(np.max(p.moment_bar))
    st = Stiffness(Section(), Material())
    exact_U = 8 * math.pi**2 * st.alpha / (ring.length / ring.R0)
    out = {"peak_moment_bar": peak, "peak_theta": float(p.theta[np.argmax(p.moment_bar)]),
           "U_pi_exact": exact_U,
           "U_pi_ringfold_rel_err": float(abs(p.energy_bar[-1] - exact_U) / exact_U)}
    if len(base.theta) and abs(base.theta[-1] - math.pi) < 1e-12:
        out["U_pi_baseline_rel_err"] = float(abs(base.energy_bar[-1] - exact_U) / exact_U)
    if len(base.theta) == 0:
        return out
    bi = int(np.argmax(base.moment_bar))
    out["baseline_peak_moment_bar"] = float(base.moment_bar[bi])
    out["baseline_peak_theta"] = float(base.theta[bi])
    monotone = bool(np.all(np.diff(p.theta) > 0))
    out["ringfold_theta_monotone"] = monotone
    if not monotone:  # np.interp needs increasing theta: S-folds make M(theta) multivalued
        return out
    M_lin = np.interp(base.theta, p.theta, p.moment_bar)
    out["max_dM_over_peak_interp"] = float(np.max(np.abs(base.moment_bar - M_lin)) / peak)
    H = CubicHermiteSpline(p.theta, p.moment_bar, p.dmoment_ds / p.dtheta_ds)
    out["max_dM_over_peak_hermite"] = float(np.max(np.abs(base.moment_bar - H(base.theta))) / peak)
    HU = CubicHermiteSpline(p.theta, p.energy_bar, p.denergy_ds / p.dtheta_ds)
    out["max_dU_over_max_U_hermite"] = float(np.max(np.abs(base.energy_bar - HU(base.theta)))
                                             / np.max(p.energy_bar))
    # exact: ringfold's own residual solved at the baseline thetas (start: X interpolated)
    problem = QuarterRodProblem(ring, st.alpha, st.beta)
    Xs = np.array([_segment_starts(fold_result, i) for i in range(len(p))])
    M_exact, U_exact = [], []
    for th in base.theta:
        x0 = np.array([np.interp(th, p.theta, Xs[:, c]) for c in range(Xs.shape[1])])
        o = newton(problem, x0, float(th))
        if not o.converged:
            M_exact = None
            break
        M_exact.append(o.evaluation.observables[0])
        U_exact.append(o.evaluation.observables[1])
    if M_exact is not None:
        out["max_dM_over_peak_exact"] = float(np.max(np.abs(base.moment_bar - np.array(M_exact))) / peak)
        out["max_dU_over_max_U_exact"] = float(np.max(np.abs(base.energy_bar - np.array(U_exact)))
                                               / np.max(p.energy_bar))
    return out


# --------------------------------------------------------------------------------------
def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats (and no cold-compile run)")
    parser.add_argument("--json", metavar="PATH", help="write the numbers to PATH as JSON")
    args = parser.parse_args(argv)
    quick = args.quick
    ring = PolygonRing(6, 0.0)

    print(f"ringfold benchmark: {RING}, single-threaded, {'quick' if quick else 'full'} run", flush=True)
    meta = {
        "date": datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
        "python": platform.python_version(), "numpy": np.__version__, "scipy": scipy.__version__,
        "numba": numba.__version__, "machine": platform.machine(), "cpus": os.cpu_count(),
        "loadavg_start": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
        "quick": quick, "ring": RING,
    }
    print("  warm-up (fresh interpreters)...", flush=True)
    warm = bench_warmup(1 if quick else 3, cold=not quick)
    print("  ringfold fold (default and original algorithm, interleaved)...", flush=True)
    original = ContinuationSettings(corrector="newton", predictor="tangent")
    reps = 5 if quick else 20
    fb, fold_result = bench_fold(ring, reps)
    ob, original_result = bench_fold(ring, reps, original)
    fb2, _ = bench_fold(ring, reps)  # again, so that a load change does not favour one
    ob2, _ = bench_fold(ring, reps, original)
    for mine, second in ((fb, fb2), (ob, ob2)):
        for key in ("fold_call_s", "wall_seconds", "fold_call_cpu_s", "continuation_s"):
            mine[key] = _stats(mine[key]["all"] + second[key]["all"])
    print("  fold + summarize...", flush=True)
    fsum = bench_fold_summarize(ring, 5 if quick else 15)
    print("  accuracy against a refined fold...", flush=True)
    acc = accuracy(ring, fold_result, original_result)
    print("  baseline solve_bvp...", flush=True)
    bb, base = bench_baseline(ring, 1 if quick else 3, fd_too=not quick)
    print("  evaluate vs FD Jacobian...", flush=True)
    ev = bench_evaluate(ring, fold_result, quick)
    ag = agreement(ring, fold_result, base)
    meta["loadavg_end"] = list(os.getloadavg()) if hasattr(os, "getloadavg") else None

    f, bl, o = fb["fold_call_s"], bb["call_s"], ob["fold_call_s"]
    ratio = {"median": bl["median"] / f["median"], "min": bl["min"] / f["min"]}
    ratio_orig = {"median": o["median"] / f["median"], "min": o["min"] / f["min"]}
    ratio_cpu = {k: bb["call_cpu_s"][k] / fb["fold_call_cpu_s"][k] for k in ("min", "median")}
    floor = fb["path_points"] * (ev["evaluate_s"]["min"] + ev["residual_s"]["min"])
    floor_lu = floor + fb["path_points"] * ev["bordered_lu_compiled_s"]["min"]

    print()
    print(f"{'quantity':58s} {'min ms':>9s} {'med ms':>9s}")
    print("-" * 78)
    wc = warm["cached"]
    print(f"{'(a) fresh process, numba cache present: import ringfold':58s} {_ms(wc['import_s'])}")
    print(f"{'    first fold() (loads cached kernels)':58s} {_ms(wc['first_fold_s'])}")
    print(f"{'    its result.wall_seconds (kernels load off the clock)':58s} {_ms(wc['first_wall_seconds'])}")
    print(f"{'    second fold() in that process':58s} {_ms(wc['second_fold_s'])}")
    print(f"{'    whole process (interpreter start to exit)':58s} {_ms(wc['process_s'])}")
    if "cold" in warm:
        c = warm["cold"]
        print(f"{'    empty numba cache: first fold() (compiles; 1 run)':58s} {1e3 * c['first_fold_s']:9.0f}")
    for tag, b_ in (("default (chord)", fb), ("original (Newton)", ob)):
        print(f"{'(b) fold(), ' + tag + ', whole call (' + str(b_['fold_call_s']['n']) + ' runs)':58s} "
              f"{_ms(b_['fold_call_s'])}")
        print(f"{'    result.wall_seconds':58s} {_ms(b_['wall_seconds'])}")
        print(f"{'    CPU time of the call (process_time)':58s} {_ms(b_['fold_call_cpu_s'])}")
        print(f"{'    continuation alone (' + str(b_['evaluations']) + ' evaluate + ' + str(b_['residual_evaluations']) + ' residual calls)':58s} "
              f"{_ms(b_['continuation_s'])}")
        print(f"{'    of which evaluate / compiled chord (fastest run)':58s} {1e3 * b_['evaluate_total_s']:9.2f} "
              f"{1e3 * b_['residual_total_s']:9.2f}")
    for label, key in (("summarize(passages=False)", "passages_false"), ("summarize() (passages searched)", "passages_true")):
        print(f"{'(b) ' + label:58s} {_ms(fsum[key]['summarize_s'])}")
        print(f"{'    fold() + ' + label:58s} {_ms(fsum[key]['fold_plus_summarize_s'])}")
    print(f"{'(c) baseline solve_bvp, analytic fun_jac (' + str(bl['n']) + ' runs)':58s} {_ms(bl)}")
    print(f"{'    CPU time of the call (process_time)':58s} {_ms(bb['call_cpu_s'])}")
    if "fd_jacobian" in bb:
        print(f"{'    baseline with solve_bvp finite-difference Jacobians (1 run)':58s} "
              f"{1e3 * bb['fd_jacobian']['call_s']:9.0f}")
    print(f"{'(d) QuarterRodProblem.evaluate (residual + Jacobian)':58s} "
          f"{1e3 * ev['evaluate_s']['min']:9.4f} {1e3 * ev['evaluate_s']['median']:9.4f}")
    for label, key in (("    QuarterRodProblem.residual alone", "residual_s"),
                       ("    compiled LU of the 53x53 bordered matrix", "bordered_lu_compiled_s"),
                       ("    numpy solve of the bordered matrix (original)", "bordered_solve_numpy_s"),
                       ("    numpy slogdet of dR/dX (original)", "slogdet_numpy_s")):
        print(f"{label:58s} {1e3 * ev[key]['min']:9.4f} {1e3 * ev[key]['median']:9.4f}")
    print(f"{'    numpy residual alone':58s} {_ms(ev['numpy_residual_s'])}")
    print(f"{'    numpy FD Jacobian, ' + str(ev['size'] + 1) + ' residual calls':58s} {_ms(ev['fd_jacobian_loop_s'])}")
    print(f"{'    numpy FD Jacobian, columns in one vectorized call':58s} {_ms(ev['fd_jacobian_batched_s'])}")
    print("-" * 78)
    print(f"speed-up baseline / ringfold fold: {ratio['median']:.0f}x (medians), {ratio['min']:.0f}x (minima); "
          f"target >= {TARGET_SPEEDUP:.0f}x: {'met' if ratio['median'] >= TARGET_SPEEDUP else 'NOT met'}; "
          f"CPU-time ratio {ratio_cpu['median']:.0f}x")
    print(f"default / original algorithm: {ratio_orig['median']:.2f}x faster (medians), {ratio_orig['min']:.2f}x (minima); "
          f"evaluate calls {fb['evaluations']} vs {ob['evaluations']} (+ {fb['residual_evaluations']} residual calls)")
    print(f"floor: {fb['path_points']} path points x (evaluate + residual) = {1e3 * floor:.2f} ms, with one LU each "
          f"{1e3 * floor_lu:.2f} ms; the fold's minimum is {f['min'] / floor_lu:.1f}x that")
    fs = fsum["passages_false"]["fold_plus_summarize_s"]
    print(f"fold + summarize(passages=False) median {1e3 * fs['median']:.1f} ms (min {1e3 * fs['min']:.1f}); "
          f"target <= {1e3 * TARGET_FOLD_SUMMARY_SECONDS:.0f} ms: "
          f"{'met' if fs['median'] <= TARGET_FOLD_SUMMARY_SECONDS else ('met by the minimum only' if fs['min'] <= TARGET_FOLD_SUMMARY_SECONDS else 'NOT met')}")
    print(f"ringfold fold median {1e3 * f['median']:.1f} ms (min {1e3 * f['min']:.1f}); "
          f"target <= {1e3 * TARGET_FOLD_SECONDS:.0f} ms: "
          f"{'met' if f['median'] <= TARGET_FOLD_SECONDS else ('met by the minimum only' if f['min'] <= TARGET_FOLD_SECONDS else 'NOT met')}")
    e_ratio = {k: ev["fd_jacobian_loop_s"][k] / ev["evaluate_s"][k] for k in ("min", "median")}
    e_ratio_b = {k: ev["fd_jacobian_batched_s"][k] / ev["evaluate_s"][k] for k in ("min", "median")}
    print(f"FD Jacobian / evaluate: {e_ratio['median']:.0f}x (loop), {e_ratio_b['median']:.0f}x (vectorized), medians")
    print(f"warm-up: first fold in a fresh process {1e3 * wc['first_fold_s']['median']:.0f} ms with the cache"
          + (f", {warm['cold']['first_fold_s']:.1f} s with an empty cache" if "cold" in warm else ""))
    print()
    rf = acc["refined"]
    print(f"accuracy against a refined fold (max_lam_step 0.005, tolerance 1e-12, {rf['path_points']} points): "
          f"peak M_bar {rf['peak_moment_bar']:.9f} at theta {rf['theta_at_peak']:.6f}, U_bar(pi) {rf['U_pi']:.10f}")
    for label in ("default", "original"):
        a_ = acc[label]
        print(f"  {label:9s} peak M_bar {a_['peak_moment_bar']:.9f} (rel. err {a_['peak_rel_err']:+.1e}), theta at peak "
              f"err {a_['theta_peak_err']:+.1e}, U_bar(pi) rel. err {a_['U_pi_rel_err']:+.1e}")
    print()
    print("agreement (same equations):")
    print(f"  ringfold peak M_bar {ag['peak_moment_bar']:.6f} at theta {ag['peak_theta']:.4f}; "
          f"baseline {ag.get('baseline_peak_moment_bar', float('nan')):.6f} at {ag.get('baseline_peak_theta', float('nan')):.4f}"
          " (its 64-step grid)")
    for key, label in (("max_dM_over_peak_interp", "np.interp of ringfold's path"),
                       ("max_dM_over_peak_hermite", "cubic Hermite of ringfold's path"),
                       ("max_dM_over_peak_exact", "ringfold re-solved at the baseline thetas")):
        if key in ag:
            print(f"  max |dM| / peak, {label:42s} {ag[key]:.2e}")
    print(f"  U_bar(pi) vs 8 pi^2 alpha R0 / L_ring = {ag['U_pi_exact']:.8f}: ringfold rel. err "
          f"{ag['U_pi_ringfold_rel_err']:.1e}, baseline {ag.get('U_pi_baseline_rel_err', float('nan')):.1e}")
    print(f"  baseline: {bb['message']}; {bb['solves']} solves, mesh {bb['nodes_min']}..{bb['nodes_max']} nodes, "
          f"max ||q| - 1| {bb['quaternion_norm_error_max']:.1e}")
    print(f"  Jacobian: numpy residual == kernel residual to {ev['residual_numpy_vs_kernel_max']:.1e}; "
          f"FD vs analytic dR/dX rel. {ev['jacobian_fd_vs_analytic_rel']:.1e}")
    print(f"load average: start {meta['loadavg_start']}, end {meta['loadavg_end']}")

    if args.json:
        data = {"meta": meta, "warmup": warm, "fold": fb, "fold_original": ob, "fold_summarize": fsum,
                "accuracy": acc, "floor_s": {"evaluations": floor, "with_lu": floor_lu},
                "ratio_original_over_default": ratio_orig, "baseline": bb, "evaluate": ev, "agreement": ag,
                "ratio_baseline_over_fold": ratio, "ratio_baseline_over_fold_cpu": ratio_cpu,"ratio_fd_over_evaluate": e_ratio,
                "ratio_fd_batched_over_evaluate": e_ratio_b,
                "targets": {"fold_seconds": TARGET_FOLD_SECONDS, "fold_summarize_seconds": TARGET_FOLD_SUMMARY_SECONDS,
                            "speedup": TARGET_SPEEDUP}}
        Path(args.json).write_text(json.dumps(data, indent=2))
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
