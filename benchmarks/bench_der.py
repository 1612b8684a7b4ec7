"""Benchmark: one full quasi-static fold of the straight hexagon with the full-ring model.

Prints, for several mesh sizes, the wall time of ``fold(..., model=Model.DER)`` (0 to pi,
lowest Hessian eigenvalues at every point included), the number of path points, the time
per point and the growth exponent of the cost with the node count; and, on the coarsest
mesh, the same fold with dense linear algebra as a plain baseline (the sparse Hessian
converted to a dense matrix before every solve). Single-threaded on purpose.

    python benchmarks/bench_der.py [--quick] [--json PATH]
"""

from __future__ import annotations

import os

for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402


def _fold(nodes: int, dense: bool = False):
    from ringfold import Model, PolygonRing, fold
    from ringfold.der import DEROptions
    from ringfold.der import model as der_model

    if dense:  # plain baseline: dense Hessian and dense solves
        original = der_model.DiscreteRingProblem._to_csc

        def dense_csc(self, nnz):
            return original(self, nnz).toarray()

        der_model.DiscreteRingProblem._to_csc = dense_csc
        try:
            options = DEROptions(nodes=nodes, stability=False)
            t0 = time.perf_counter()
            result = fold(PolygonRing(6, 0.0), model=Model.DER, options=options)
            return result, time.perf_counter() - t0
        finally:
            der_model.DiscreteRingProblem._to_csc = original
    t0 = time.perf_counter()
    result = fold(PolygonRing(6, 0.0), model=Model.DER, options=DEROptions(nodes=nodes))
    return result, time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer mesh sizes, no dense baseline")
    parser.add_argument("--json", type=str, default=None, help="write the numbers to this file")
    args = parser.parse_args()
    from ringfold import PolygonRing, fold, summarize

    rod = summarize(fold(PolygonRing(6, 0.0)))
    _fold(60)  # JIT warm-up (loads the on-disk cache)
    sizes = [120, 240] if args.quick else [120, 240, 480, 960]
    rows = []
    print(f"{'nodes':>6} {'unknowns':>9} {'points':>7} {'wall s':>8} {'ms/point':>9} {'peak M':>9} {'rel. to rod':>11}")
    for n in sizes:
        result, wall = _fold(n)
        s = summarize(result)
        rows.append({"nodes": len(result.node_s), "unknowns": int(result.model_data["unknowns"].shape[1]),
                     "points": len(result.path), "wall_seconds": wall, "fold_seconds": result.wall_seconds,
                     "peak_moment": s.peak_moment, "peak_error_vs_rod": s.peak_moment / rod.peak_moment - 1})
        r = rows[-1]
        print(f"{r['nodes']:>6} {r['unknowns']:>9} {r['points']:>7} {wall:>8.2f} {1e3 * wall / r['points']:>9.1f} "
              f"{s.peak_moment:>9.5f} {r['peak_error_vs_rod']:>+11.2e}")
    if len(rows) > 1:
        n = np.log([r["nodes"] for r in rows])
        t = np.log([r["wall_seconds"] for r in rows])
        per = np.log([r["wall_seconds"] / r["points"] for r in rows])
        print(f"cost growth: wall ~ N^{np.polyfit(n, t, 1)[0]:.2f}, per path point ~ N^{np.polyfit(n, per, 1)[0]:.2f}")
    target = next((r for r in rows if r["nodes"] >= 240), None)
    if target:
        print(f"target: full fold with >= 240 nodes in <= 5 s: {target['wall_seconds']:.2f} s at "
              f"{target['nodes']} nodes -> {'met' if target['wall_seconds'] <= 5 else 'missed'}")
    out = {"rows": rows, "rod_peak_moment": rod.peak_moment}
    if not args.quick:
        result, wall_dense = _fold(120, dense=True)
        _, wall_sparse_nostab = _fold_nostab(120)
        print(f"plain baseline (dense Hessian, dense solves) at {len(result.node_s)} nodes: {wall_dense:.2f} s; "
              f"sparse without eigenvalues {wall_sparse_nostab:.2f} s -> {wall_dense / wall_sparse_nostab:.1f}x")
        out["dense_baseline_seconds"] = wall_dense
        out["sparse_no_stability_seconds"] = wall_sparse_nostab
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)


def _fold_nostab(nodes: int):
    from ringfold import Model, PolygonRing, fold
    from ringfold.der import DEROptions

    t0 = time.perf_counter()
    result = fold(PolygonRing(6, 0.0), model=Model.DER, options=DEROptions(nodes=nodes, stability=False))
    return result, time.perf_counter() - t0


if __name__ == "__main__":
    main()
