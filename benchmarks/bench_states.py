"""Benchmark of the stable-state search (ringfold.states): catalogs, the free-ring solver, the atlas.

Prints times and ratios against plain baselines; asserts nothing; always exits 0.

- one state: ringfold's Newton on the full ring (compiled energy, exact sparse Hessian,
  banded LU) against scipy.optimize.minimize (L-BFGS-B on the same compiled energy and
  gradient) from the same seed, to the same state;
- eigenvalues: ringfold's shift-invert Lanczos with the rigid motions projected out
  against numpy's dense eigvalsh of the same (length-metric) Hessian;
- catalogs: ringfold.states.catalog.state_catalog of the hexagon c = 0 and c = 3, the
  circle and the octagon c = 0 (target: under 30 s each);
- the atlas: ringfold.states.atlas.run_atlas of the hexagon over COUNT curvatures on a
  local Dask cluster of 2 workers (target: 101 curvatures in under 10 minutes).

    PYTHONPATH=src python benchmarks/bench_states.py            # atlas of 21 curvatures
    PYTHONPATH=src python benchmarks/bench_states.py --atlas 101 # the full atlas (minutes)
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

for _name in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

import numpy as np  # noqa: E402


def best_of(f, repeats: int = 3) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t0)
    return min(times), out


def bench_one_state(nodes: int = 240) -> None:
    import scipy.optimize

    from ringfold.der.free import shifted_curvature_seed, solve_state
    from ringfold.geometry import PolygonRing
    from ringfold.section import Material, Section
    from ringfold.states.der import free_ring_problem

    problem = free_ring_problem(PolygonRing(6, 0.0), Section(), Material(), nodes)
    z, _ = shifted_curvature_seed(problem, 2)
    u0 = problem.pin(z)
    solve_state(problem, u0)  # compiled kernels loaded
    t_newton, solution = best_of(lambda: solve_state(problem, u0))

    def energy_and_gradient(u):
        ev = problem.evaluate(u, 0.0)
        # the gradient of the whole energy (with the gauge term) is the residual
        total = float(problem._en[0] + problem._en[1] + problem._en[2] + problem._en[3])
        return total, ev.residual

    t_lbfgs, opt = best_of(lambda: scipy.optimize.minimize(energy_and_gradient, u0, jac=True, method="L-BFGS-B",
                                                           options={"maxiter": 200000, "gtol": 1e-7, "ftol": 1e-15}),
                           repeats=1)
    print(f"one state (hexagon c = 0, three loops, {problem.N} nodes, {problem.size} unknowns):")
    print(f"  ringfold Newton      {t_newton * 1e3:9.1f} ms  ({solution.iterations} iterations, "
          f"max |grad| {solution.residual:.1e}, U = {solution.energy_bar:.8f})")
    print(f"  scipy L-BFGS-B       {t_lbfgs * 1e3:9.1f} ms  ({opt.nit} iterations, max |grad| "
          f"{np.max(np.abs(opt.jac)):.1e}, U = {float(problem.evaluate(opt.x, 0.0).observables[1]):.8f})")
    print(f"  ratio                {t_lbfgs / t_newton:9.1f} x")


def bench_eigenvalues(nodes: int = 240) -> None:
    import scipy.sparse

    from ringfold.der import _kernels as K
    from ringfold.der.free import rigid_modes, shifted_curvature_seed, solve_state, state_eigenvalues
    from ringfold.geometry import PolygonRing
    from ringfold.section import Material, Section
    from ringfold.states.der import free_ring_problem

    problem = free_ring_problem(PolygonRing(6, 0.0), Section(), Material(), nodes)
    z, _ = shifted_curvature_seed(problem, 2)
    solution = solve_state(problem, problem.pin(z))
    t_ours, ours = best_of(lambda: state_eigenvalues(problem, solution.u))

    def dense():
        zf = problem.full_vector(solution.u, 0.0)
        lengths = np.repeat(problem.lvor, K.BLOCK)
        scale = scipy.sparse.diags(1.0 / np.sqrt(lengths))
        A = (scale @ problem.full_hessian(zf) @ scale).toarray()
        W, _ = np.linalg.qr(np.sqrt(lengths)[:, None] * rigid_modes(problem, zf))
        P = np.eye(len(A)) - W @ W.T
        vals = np.linalg.eigvalsh(P @ A @ P)
        return np.sort(vals[np.abs(vals) > 1e-3])[:4]  # the six projected rigid modes are ~1e-6

    t_dense, reference = best_of(dense, repeats=1)
    print(f"lowest eigenvalues ({7 * problem.N} unknowns): ringfold {t_ours * 1e3:.1f} ms, dense eigvalsh "
          f"{t_dense * 1e3:.1f} ms (ratio {t_dense / t_ours:.1f} x); largest difference "
          f"{np.max(np.abs(ours - reference)):.1e} (values {np.round(ours, 5)})")


def bench_catalogs() -> None:
    from ringfold.geometry import CircleRing, PolygonRing
    from ringfold.states.catalog import state_catalog

    state_catalog(CircleRing())  # compiled kernels loaded
    print("state catalogs (target: under 30 s each):")
    for ring in (PolygonRing(6, 0.0), PolygonRing(6, 3.0), CircleRing(), PolygonRing(8, 0.0)):
        t, catalog = best_of(lambda: state_catalog(ring), repeats=1)
        print(f"  {ring.description:<58} {t:6.1f} s  {len(catalog.states)} states, {len(catalog.stable)} stable")


def bench_atlas(count: int) -> None:
    from ringfold.geometry import admissible_curvature_range
    from ringfold.states.atlas import run_atlas

    curvatures = list(np.linspace(*admissible_curvature_range(6), count))
    with tempfile.TemporaryDirectory() as folder:
        t0 = time.perf_counter()
        atlas = run_atlas(6, curvatures, os.path.join(folder, "atlas.nc"), workers=2)
        wall = time.perf_counter() - t0
    print(f"atlas of the hexagon, {count} curvatures on 2 local Dask workers: {wall:.1f} s wall "
          f"({wall / count:.2f} s per curvature; target for 101: under 600 s)")
    for c0, c1, n in atlas.count_intervals():
        print(f"  c in [{c0:+.3f}, {c1:+.3f}]: {n} stable")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--atlas", type=int, default=21, help="curvatures of the atlas (default 21; 101: minutes)")
    args = parser.parse_args()
    bench_one_state()
    bench_eigenvalues()
    bench_catalogs()
    bench_atlas(args.atlas)


if __name__ == "__main__":
    main()
