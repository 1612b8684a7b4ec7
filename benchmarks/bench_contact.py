"""Benchmark: the full-ring fold of the straight hexagon with self-contact against the same fold without.

The straight hexagon's symmetric fold brings its two loading corners into contact at
theta ~ 2.43 and ends with them pressed together (the contact model's hardest stretch:
renumbering, barrier, guarded steps). Prints, at 240 and 960 nodes, the wall time of
``fold(..., model=Model.DER)`` without and with contact (lowest Hessian eigenvalues at
every point included, as by default), the number of path points, the time per point,
the ratio with/without and the growth exponent of the cost with the node count.
Targets: contact costs at most twice the contact-free fold, and grows no faster than
``N^1.5``. Single-threaded on purpose. ``--before`` runs the same with the linear algebra
before the banded solver (SuperLU for every factorisation, ARPACK's default Lanczos
basis), for a before/after comparison.

    python benchmarks/bench_contact.py [--quick] [--before] [--json PATH]
"""

from __future__ import annotations

import os

for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse
import json
import time

import numpy as np


def _fold(nodes: int, contact: bool):
    from ringfold import Model, PolygonRing, fold
    from ringfold.der import DEROptions

    t0, c0 = time.perf_counter(), time.process_time()
    result = fold(PolygonRing(6, 0.0), model=Model.DER, options=DEROptions(nodes=nodes, contact=contact or None))
    _fold.cpu = time.process_time() - c0
    return result, time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="240 and 480 nodes only")
    parser.add_argument("--json", type=str, default=None, help="write the numbers to this file")
    parser.add_argument("--before", action="store_true", help="the linear algebra before the banded solver")
    args = parser.parse_args()
    if args.before:
        import ringfold.banded
        import ringfold.der.solve

        ringfold.banded.BAND_LIMIT, ringfold.der.solve.LANCZOS_VECTORS = -1, None
        print("linear algebra before the banded solver (SuperLU, ARPACK's default basis)")
    _fold(60, True)  # JIT warm-up (loads the on-disk cache of both kernels)
    sizes = [240, 480] if args.quick else [240, 960]
    rows = []
    print(f"{'nodes':>6} {'contact':>8} {'points':>7} {'wall s':>8} {'CPU s':>6} {'ms/point':>9} {'pairs at end':>13} "
          f"{'min gap':>8} {'renumber':>9}")
    for n in sizes:
        for contact in (False, True):
            result, wall = _fold(n, contact)
            md = result.model_data
            row = {"nodes": len(result.node_s), "contact": contact, "points": len(result.path), "wall_seconds": wall,
                   "cpu_seconds": _fold.cpu, "status": result.status.value}
            if contact:
                row.update(pairs_at_end=int(md["contact_pairs"][-1]), min_gap=float(np.min(md["contact_min_gap"])),
                           renumberings=int(md["contact_renumberings"]))
            rows.append(row)
            print(f"{row['nodes']:>6} {'yes' if contact else 'no':>8} {row['points']:>7} {wall:>8.2f} {_fold.cpu:>6.2f} "
                  f"{1e3 * wall / row['points']:>9.1f} {row.get('pairs_at_end', '-'):>13} "
                  f"{row.get('min_gap', float('nan')):>8.4f} {row.get('renumberings', '-'):>9}")
    out = {"rows": rows}
    for contact in (False, True):
        sel = [r for r in rows if r["contact"] is contact]
        n = np.log([r["nodes"] for r in sel])
        t = np.log([r["wall_seconds"] for r in sel])
        per = np.log([r["wall_seconds"] / r["points"] for r in sel])
        key = "with" if contact else "without"
        out[f"growth_{key}"] = float(np.polyfit(n, t, 1)[0])
        out[f"growth_per_point_{key}"] = float(np.polyfit(n, per, 1)[0])
        print(f"cost growth {key} contact: wall ~ N^{out[f'growth_{key}']:.2f}, "
              f"per path point ~ N^{out[f'growth_per_point_{key}']:.2f}")
    for n in sizes:
        pair = [r for r in rows if r["nodes"] >= n][:2]
        ratio = pair[1]["wall_seconds"] / pair[0]["wall_seconds"]
        out[f"ratio_{pair[0]['nodes']}"] = ratio
        print(f"contact / no contact at {pair[0]['nodes']} nodes: {ratio:.2f}x "
              f"(target <= 2x: {'met' if ratio <= 2.0 else 'missed'})")
    growth = out["growth_with"]
    print(f"growth with contact N^{growth:.2f} (target <= N^1.5: {'met' if growth <= 1.5 else 'missed'})")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)


if __name__ == "__main__":
    main()
