"""Benchmark of ``ringfold.fold`` against a plain ``scipy.integrate.solve_bvp`` baseline.

Run from the repository root (the package need not be installed)::

    PYTHONPATH=src python benchmarks/bench_fold.py [--quick] [--json PATH]

Measures, single-threaded (the thread variables are forced to 1 before numpy/numba load):

a. JIT warm-up: the first ``fold()`` in a fresh interpreter, once with the on-disk numba
   cache as it is (cache loading) and once with an empty cache directory
   (``NUMBA_CACHE_DIR`` pointed at a temporary directory: true compilation; the
   repository's cache is not touched);
b. one full fold of the straight hexagon ``PolygonRing(6, 0.0)`` at default accuracy, after
   warm-up, repeated: wall clock of the whole ``fold()`` call and ``result.wall_seconds``;
   plus a breakdown (number of residual/Jacobian evaluations and time spent in them);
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
from ringfold.continuation import ContinuationSettings, continue_branch, newton  # noqa: E402
from ringfold.fold import fold  # noqa: E402
from ringfold.geometry import PolygonRing  # noqa: E402
from ringfold.rod.model import QuarterRodProblem  # noqa: E402
from ringfold.section import Material, Section, Stiffness  # noqa: E402

TARGET_FOLD_SECONDS = 0.050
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

    def evaluate(self, x, lam):
        t = time.perf_counter()
        ev = self.problem.evaluate(x, lam)
        self.seconds += time.perf_counter() - t
        self.calls += 1
        return ev


def bench_fold(ring, repeats: int) -> tuple[dict, object]:
    t = time.perf_counter()
    result = fold(ring)  # in-process warm-up (loads the compiled kernels)
    first = time.perf_counter() - t
    walls, inner, cpu = [], [], []
    for _ in range(repeats):
        c = time.process_time()
        t = time.perf_counter()
        result = fold(ring)
        walls.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
        inner.append(result.wall_seconds)
    # breakdown: the same continuation as fold(), with a counting wrapper
    st = Stiffness(Section(), Material())
    problem = QuarterRodProblem(ring, st.alpha, st.beta)
    cont, evals, eval_s = [], [], []
    for _ in range(max(3, repeats // 4)):
        timed = _TimedProblem(problem)
        t = time.perf_counter()
        branch = continue_branch(timed, problem.deployed_guess(), 0.0, math.pi, ContinuationSettings())
        cont.append(time.perf_counter() - t)
        evals.append(timed.calls)
        eval_s.append(timed.seconds)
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
        "evaluations": evals[i],
        "evaluate_total_s": eval_s[i],
        "newton_iterations_mean": float(np.mean(branch.iterations)),
    }
    return out, result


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
    print("  ringfold fold...", flush=True)
    fb, fold_result = bench_fold(ring, 5 if quick else 20)
    print("  baseline solve_bvp...", flush=True)
    bb, base = bench_baseline(ring, 1 if quick else 3, fd_too=not quick)
    print("  evaluate vs FD Jacobian...", flush=True)
    ev = bench_evaluate(ring, fold_result, quick)
    ag = agreement(ring, fold_result, base)
    meta["loadavg_end"] = list(os.getloadavg()) if hasattr(os, "getloadavg") else None

    f, bl = fb["fold_call_s"], bb["call_s"]
    ratio = {"median": bl["median"] / f["median"], "min": bl["min"] / f["min"]}
    ratio_cpu = {k: bb["call_cpu_s"][k] / fb["fold_call_cpu_s"][k] for k in ("min", "median")}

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
    print(f"{'(b) ringfold fold(), whole call (' + str(f['n']) + ' runs)':58s} {_ms(f)}")
    print(f"{'    result.wall_seconds':58s} {_ms(fb['wall_seconds'])}")
    print(f"{'    CPU time of the call (process_time)':58s} {_ms(fb['fold_call_cpu_s'])}")
    print(f"{'    continuation alone (' + str(fb['evaluations']) + ' evaluate calls)':58s} {_ms(fb['continuation_s'])}")
    print(f"{'    of which in evaluate (fastest run)':58s} {1e3 * fb['evaluate_total_s']:9.2f}")
    print(f"{'(c) baseline solve_bvp, analytic fun_jac (' + str(bl['n']) + ' runs)':58s} {_ms(bl)}")
    print(f"{'    CPU time of the call (process_time)':58s} {_ms(bb['call_cpu_s'])}")
    if "fd_jacobian" in bb:
        print(f"{'    baseline with solve_bvp finite-difference Jacobians (1 run)':58s} "
              f"{1e3 * bb['fd_jacobian']['call_s']:9.0f}")
    print(f"{'(d) QuarterRodProblem.evaluate (residual + Jacobian)':58s} "
          f"{1e3 * ev['evaluate_s']['min']:9.4f} {1e3 * ev['evaluate_s']['median']:9.4f}")
    print(f"{'    numpy residual alone':58s} {_ms(ev['numpy_residual_s'])}")
    print(f"{'    numpy FD Jacobian, ' + str(ev['size'] + 1) + ' residual calls':58s} {_ms(ev['fd_jacobian_loop_s'])}")
    print(f"{'    numpy FD Jacobian, columns in one vectorized call':58s} {_ms(ev['fd_jacobian_batched_s'])}")
    print("-" * 78)
    print(f"speed-up baseline / ringfold fold: {ratio['median']:.0f}x (medians), {ratio['min']:.0f}x (minima); "
          f"target >= {TARGET_SPEEDUP:.0f}x: {'met' if ratio['median'] >= TARGET_SPEEDUP else 'NOT met'}; "
          f"CPU-time ratio {ratio_cpu['median']:.0f}x")
    print(f"ringfold fold median {1e3 * f['median']:.1f} ms (min {1e3 * f['min']:.1f}); "
          f"target <= {1e3 * TARGET_FOLD_SECONDS:.0f} ms: "
          f"{'met' if f['median'] <= TARGET_FOLD_SECONDS else ('met by the minimum only' if f['min'] <= TARGET_FOLD_SECONDS else 'NOT met')}")
    e_ratio = {k: ev["fd_jacobian_loop_s"][k] / ev["evaluate_s"][k] for k in ("min", "median")}
    e_ratio_b = {k: ev["fd_jacobian_batched_s"][k] / ev["evaluate_s"][k] for k in ("min", "median")}
    print(f"FD Jacobian / evaluate: {e_ratio['median']:.0f}x (loop), {e_ratio_b['median']:.0f}x (vectorized), medians")
    print(f"warm-up: first fold in a fresh process {1e3 * wc['first_fold_s']['median']:.0f} ms with the cache"
          + (f", {warm['cold']['first_fold_s']:.1f} s with an empty cache" if "cold" in warm else ""))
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
        data = {"meta": meta, "warmup": warm, "fold": fb, "baseline": bb, "evaluate": ev, "agreement": ag,
                "ratio_baseline_over_fold": ratio, "ratio_baseline_over_fold_cpu": ratio_cpu,"ratio_fd_over_evaluate": e_ratio,
                "ratio_fd_batched_over_evaluate": e_ratio_b,
                "targets": {"fold_seconds": TARGET_FOLD_SECONDS, "speedup": TARGET_SPEEDUP}}
        Path(args.json).write_text(json.dumps(data, indent=2))
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
