"""Benchmark: one full quasi-static fold of the straight hexagon with the full-ring model.

Prints, for several mesh sizes, the wall time (median and min over repeats) of
``fold(PolygonRing(6, 0.0), model=Model.DER, options=DEROptions(nodes=N))`` (0 to pi,
the lowest three Hessian eigenvalues at every path point included), the path points,
the Newton iterations of the accepted correctors, the time per point, the growth
exponent of the cost with the node count, and the same folds with the algorithm before
the banded solver measured in the same run as the baseline (SuperLU with the natural
column order for every factorisation, ARPACK's default Lanczos basis), with the ratios
and the largest changes of the results (peak moment, ``U_bar(pi)``, packing ratio).
Single-threaded on purpose.

    python benchmarks/bench_der.py [--quick] [--repeats R] [--dense] [--json PATH]

``--quick``: 120 and 240 nodes, one repeat. ``--dense``: also the plain baseline of a
dense Hessian with dense solves at 120 nodes (about 25 s).
"""

from __future__ import annotations

import os

for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import contextlib  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402


@contextlib.contextmanager
def _baseline():
    """The linear algebra before the banded solver: SuperLU everywhere, ARPACK's default ncv
    (private switches of ``ringfold.banded`` and ``ringfold.der.solve``)."""
    import ringfold.banded
    import ringfold.der.solve

    saved = ringfold.banded.BAND_LIMIT, ringfold.der.solve.LANCZOS_VECTORS
    ringfold.banded.BAND_LIMIT, ringfold.der.solve.LANCZOS_VECTORS = -1, None
    try:
        yield
    finally:
        ringfold.banded.BAND_LIMIT, ringfold.der.solve.LANCZOS_VECTORS = saved


def _fold(nodes: int, baseline: bool = False, stability: bool = True):
    from ringfold import Model, PolygonRing, fold
    from ringfold.der import DEROptions
    from ringfold.der.solve import DEFAULT_CONTINUATION

    settings = DEFAULT_CONTINUATION  # the same steps and tolerances before and after
    with _baseline() if baseline else contextlib.nullcontext():
        t0, c0 = time.perf_counter(), time.process_time()
        result = fold(PolygonRing(6, 0.0), model=Model.DER, options=DEROptions(nodes=nodes, stability=stability),
                      continuation=settings)
        _fold.cpu = time.process_time() - c0
        return result, time.perf_counter() - t0


def _dense_fold(nodes: int):
    """Plain baseline: the sparse Hessian converted to a dense matrix before every solve."""
    from ringfold.der import model as der_model

    original = der_model.DiscreteRingProblem._csc

    def dense_csc(self, data):
        return original(self, data).toarray()

    der_model.DiscreteRingProblem._csc = dense_csc
    try:
        return _fold(nodes, stability=False)
    finally:
        der_model.DiscreteRingProblem._csc = original


def _measure(nodes: int, repeats: int, baseline: bool) -> dict:
    from ringfold import summarize

    walls, cpus = [], []
    for _ in range(repeats):
        result, wall = _fold(nodes, baseline)
        walls.append(wall)
        cpus.append(_fold.cpu)
    s = summarize(result)
    return {"nodes": len(result.node_s), "unknowns": int(result.model_data["unknowns"].shape[1]),
            "points": len(result.path), "newton_iterations": int(np.sum(result.path.iterations)),
            "wall_median": statistics.median(walls), "wall_min": min(walls), "cpu_median": statistics.median(cpus),
            "fold_seconds": result.wall_seconds,
            "peak_moment": s.peak_moment, "energy_at_pi": float(result.path.energy_bar[-1]),
            "packing_ratio": s.packing_ratio, "status": result.status.value}


def _growth(rows: list[dict], key: str = "wall_median") -> tuple[float, float]:
    n = np.log([r["nodes"] for r in rows])
    t = np.log([r[key] for r in rows])
    per = np.log([r[key] / r["points"] for r in rows])
    return float(np.polyfit(n, t, 1)[0]), float(np.polyfit(n, per, 1)[0])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="120 and 240 nodes, one repeat")
    parser.add_argument("--repeats", type=int, default=None, help="repeats per size (default 3, 1 with --quick)")
    parser.add_argument("--dense", action="store_true", help="also the dense-Hessian baseline at 120 nodes")
    parser.add_argument("--json", type=str, default=None, help="write the numbers to this file")
    args = parser.parse_args()
    from ringfold import PolygonRing, fold, summarize

    repeats = args.repeats or (1 if args.quick else 3)
    rod = summarize(fold(PolygonRing(6, 0.0)))
    _fold(60)  # JIT warm-up (loads the on-disk cache)
    _fold(60, baseline=True)
    sizes = [120, 240] if args.quick else [120, 240, 480, 960]
    rows, base = [], []
    print(f"straight hexagon, 0 to pi with stability; wall s as median / min over {repeats} repeat(s), "
          f"CPU s (process time, median; less sensitive to other jobs on the machine)")
    print(f"{'nodes':>6} {'unknowns':>9} {'algorithm':>9} {'points':>7} {'Newton':>7} {'median s':>9} {'min s':>7} "
          f"{'CPU s':>6} {'ms/point':>9} {'speed-up':>9} {'peak M':>10}")
    for n in sizes:
        for baseline, sink in ((True, base), (False, rows)):
            r = _measure(n, repeats, baseline)
            sink.append(r)
            speed = f"{base[-1]['wall_median'] / r['wall_median']:.2f}x" if not baseline else "-"
            print(f"{r['nodes']:>6} {r['unknowns']:>9} {'before' if baseline else 'banded':>9} {r['points']:>7} "
                  f"{r['newton_iterations']:>7} {r['wall_median']:>9.2f} {r['wall_min']:>7.2f} {r['cpu_median']:>6.2f} "
                  f"{1e3 * r['wall_median'] / r['points']:>9.1f} {speed:>9} {r['peak_moment']:>10.6f}")
    out = {"repeats": repeats, "rows": rows, "baseline_rows": base, "rod_peak_moment": rod.peak_moment}
    for label, sel in (("banded", rows), ("before", base)):
        g, gp = _growth(sel)
        out[f"growth_{label}"], out[f"growth_per_point_{label}"] = g, gp
        print(f"cost growth ({label}): wall ~ N^{g:.2f}, per path point ~ N^{gp:.2f} over {sel[0]['nodes']}-"
              f"{sel[-1]['nodes']} nodes")
    changes = {}
    for key in ("peak_moment", "energy_at_pi", "packing_ratio"):
        changes[key] = max(abs(r[key] / b[key] - 1) for r, b in zip(rows, base))
    out["largest_relative_change"] = changes
    print("largest relative change of the results vs before: "
          + ", ".join(f"{k} {v:.1e}" for k, v in changes.items()))
    r240 = next((r for r in rows if r["nodes"] >= 240), None)
    if r240:
        met = "met" if r240["wall_median"] <= 1 else "missed"
        print(f"target 240 nodes <= 1 s: {r240['wall_median']:.2f} s -> {met}")
    r960 = next((r for r in rows if r["nodes"] >= 960), None)
    if r960 and r240:
        g = float(np.log(r960["wall_median"] / r240["wall_median"]) / np.log(r960["nodes"] / r240["nodes"]))
        out["growth_240_960"] = g
        met = "met" if r960["wall_median"] <= 5 else "missed"
        print(f"target 960 nodes <= 5 s: {r960['wall_median']:.2f} s -> {met}; "
              f"growth 240 -> 960 N^{g:.2f} (target <= N^1.2: {'met' if g <= 1.2 else 'missed'})")
    if args.dense:
        result, wall_dense = _dense_fold(120)
        _, wall_sparse = _fold(120, stability=False)
        print(f"plain baseline (dense Hessian, dense solves) at {len(result.node_s)} nodes: {wall_dense:.2f} s; "
              f"banded without eigenvalues {wall_sparse:.2f} s -> {wall_dense / wall_sparse:.1f}x")
        out["dense_baseline_seconds"] = wall_dense
        out["banded_no_stability_seconds"] = wall_sparse
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)


if __name__ == "__main__":
    main()
