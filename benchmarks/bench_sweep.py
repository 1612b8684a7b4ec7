"""Benchmark of design-space sweeps: designs per second on 2 cores against a serial loop.

Run from the repository root::

    python benchmarks/bench_sweep.py [--rod-designs 100] [--der-designs 6] [--repeats 2] [--json PATH]

What is measured (every number single-threaded per process: the thread variables are
forced to 1 before numpy/numba load, here and in the Dask workers, which inherit them):

- the workload: the single-layer hexagon over ``--rod-designs`` curvatures strictly inside
  its admissible range (``ringfold sweep --curvature admissible:N``), rod model; and the
  same hexagon over ``--der-designs`` curvatures with the full-ring model at the sweep's
  default mesh (120 nodes, ``SweepSettings``); fast summary (the sweep default);
- serial baseline: :func:`ringfold.sweep.run_sweep` with ``backend="serial"``: a plain loop in
  this process that folds, summarizes and journals each design (after a warm-up fold that
  loads the compiled kernels);
- 2 cores: ``run_sweep`` on a ``LocalCluster(n_workers=2, threads_per_worker=1)`` that was
  started beforehand and warmed up (one fold per worker), so the rate is the steady
  state: submission to the last journaled design. The cluster's start-up and warm-up are
  reported separately, and so is the rate with them included;
- CPU time: for the serial loop this process's, for the cluster the workers' summed
  ``time.process_time`` (the client's journaling is not in it), per design. On a shared
  machine the wall-clock rates measure the contention as much as the code; the CPU time
  per design is what the code costs, and ``2000 / (CPU ms per design)`` is the rate two
  free cores would reach (printed as "2 free cores"; not a measurement);
- each run writes a fresh store (nothing reused); the consolidation into NetCDF at the end
  is timed separately (``store``); the per-design fold and summary times (medians of the
  stored ``wall_seconds`` and ``summary_seconds``) show where a design's time goes.

Rates are designs per second over the evaluation phase; the best and the median of
``--repeats`` runs are printed (the machine may be shared). The script reports and never
asserts; it exits 0.
"""

from __future__ import annotations

import os

for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import datetime  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

try:
    import ringfold  # noqa: F401
except ImportError:  # not installed: use the source tree
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "src"))

from ringfold.sweep import Design, GridSpace, SweepSettings, evaluate_design, run_sweep  # noqa: E402


#: Rod designs per second on the default 2-worker cluster that issue 14 asks for.
TARGET_RATE = 100.0


def _load() -> str:
    try:
        return " ".join(f"{v:.2f}" for v in os.getloadavg())
    except OSError:
        return "n/a"


def _cpu(client) -> float:
    """CPU seconds used so far: by this process, or summed over the cluster's workers."""
    if client is None:
        return time.process_time()
    return sum(client.run(time.process_time).values())


def _run(space, settings, backend, client=None):
    with tempfile.TemporaryDirectory() as tmp:
        cpu0 = _cpu(client)
        t0 = time.perf_counter()
        out = run_sweep(space, Path(tmp) / "bench.nc", settings=settings, backend=backend, scheduler=client)
        total = time.perf_counter() - t0
        cpu = _cpu(client) - cpu0
    ds = out.dataset
    ok = int((ds.status.values == "completed").sum())
    return {"designs": out.computed, "completed": ok, "seconds": out.seconds, "rate": out.computed / out.seconds,
            "store_seconds": total - out.seconds, "cpu_ms_per_design": 1e3 * cpu / out.computed,
            "fold_ms_median": 1e3 * float(statistics.median(ds.wall_seconds.values)),
            "summary_ms_median": 1e3 * float(statistics.median(ds.summary_seconds.values))}


def _summary(runs):
    rates = [r["rate"] for r in runs]
    return {"best": max(rates), "median": statistics.median(rates), "runs": runs}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rod-designs", type=int, default=100)
    ap.add_argument("--der-designs", type=int, default=6)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()

    from distributed import Client, LocalCluster

    settings = SweepSettings()
    cases = {"rod": GridSpace({"curvature": {"admissible": args.rod_designs}}, fixed={"model": "rod"}),
             "der": GridSpace({"curvature": {"admissible": args.der_designs}}, fixed={"model": "der"})}
    report = {"date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
              "machine": f"{os.cpu_count()} CPUs, {platform.processor() or platform.machine()}",
              "python": platform.python_version(), "load_before": _load(), "results": {}}

    # warm-up in this process (kernels from the on-disk numba cache)
    for model in ("rod", "der"):
        evaluate_design(Design(curvature=-1.0, model=model), settings)

    t0 = time.perf_counter()
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address="127.0.0.1:0")
    client = Client(cluster)
    startup = time.perf_counter() - t0
    t0 = time.perf_counter()
    workers = list(client.scheduler_info()["workers"])
    warm = [client.submit(evaluate_design, Design(curvature=-1.0, model=m), settings, workers=[w], pure=False)
            for w in workers for m in ("rod", "der")]
    client.gather(warm)
    warmup = time.perf_counter() - t0
    report["cluster"] = {"startup_seconds": startup, "warmup_seconds": warmup, "workers": len(workers)}
    try:
        for name, space in cases.items():
            serial = [_run(space, settings, "serial") for _ in range(args.repeats)]
            dask2 = [_run(space, settings, "scheduler", client) for _ in range(args.repeats)]
            s, d = _summary(serial), _summary(dask2)
            n = dask2[0]["designs"]
            cold = n / (min(r["seconds"] for r in dask2) + startup + warmup)
            report["results"][name] = {"serial": s, "local_cluster_2": d, "speedup_median": d["median"] / s["median"],
                                       "rate_with_startup": cold}
    finally:
        client.close()
        cluster.close()
    report["load_after"] = _load()

    print(f"ringfold sweep benchmark, {report['date']}, {report['machine']}, Python {report['python']}")
    print(f"load average before {report['load_before']}, after {report['load_after']}")
    print(f"LocalCluster(2 workers): start {startup:.2f} s, warm-up (one rod and one full-ring fold per worker) "
          f"{warmup:.2f} s")
    print(f"{'workload':34s} {'serial d/s':>16s} {'2 workers d/s':>16s} {'speed-up':>9s} {'incl. start':>12s}")
    for name, r in report["results"].items():
        n = r["serial"]["runs"][0]["designs"]
        label = f"hexagon, {'rod' if name == 'rod' else 'full ring (120 nodes)'}, {n} designs"
        print(f"{label:34s} {r['serial']['median']:7.2f} (max {r['serial']['best']:5.2f})"
              f" {r['local_cluster_2']['median']:7.2f} (max {r['local_cluster_2']['best']:5.2f})"
              f" {r['speedup_median']:8.2f}x {r['rate_with_startup']:11.2f}")
        comp = r["serial"]["runs"][0]["completed"]
        per = r["serial"]["runs"][0]
        print(f"{'':34s} completed {comp}/{n}; per design (serial, median): fold {per['fold_ms_median']:.1f} ms, "
              f"summary {per['summary_ms_median']:.1f} ms; store consolidation "
              f"{statistics.median(x['store_seconds'] for x in r['local_cluster_2']['runs']):.2f} s")
        cpu_s = min(x["cpu_ms_per_design"] for x in r["serial"]["runs"])
        cpu_d = min(x["cpu_ms_per_design"] for x in r["local_cluster_2"]["runs"])
        r["cpu_ms_per_design"] = {"serial": cpu_s, "workers": cpu_d}
        print(f"{'':34s} CPU per design: serial {cpu_s:.1f} ms, on a worker {cpu_d:.1f} ms -> 2 free cores "
              f"{2000 / cpu_d:.1f} designs/s, 1 free core {1000 / cpu_s:.1f} designs/s")
    target = report["results"]["rod"]["local_cluster_2"]["best"]
    free = 2000 / report["results"]["rod"]["cpu_ms_per_design"]["workers"]
    print(f"target >= {TARGET_RATE:g} rod designs/s on 2 cores: {'met' if target >= TARGET_RATE else 'not met'} as "
          f"measured (best {target:.1f}); {'met' if free >= TARGET_RATE else 'not met'} on two free cores "
          f"({free:.1f}, from CPU time)")
    if args.json:
        args.json.write_text(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
