"""Plain baseline for the benchmark: the quarter-ring rod BVP with ``scipy.integrate.solve_bvp``.

Contract: solve THE SAME normalized equations and boundary conditions as
:mod:`ringfold.rod` (SPEC sections 3 and 7, 'force-free' symmetric end) the way a plain
scientific-Python user would, so that the benchmark has an honest reference for both
speed and correctness. It deliberately does not reuse ringfold's kernels, continuation
or Newton solver; it only takes the ring geometry (segment lengths and natural
curvatures) and the flat start values from :class:`ringfold.rod.model.QuarterRodProblem`.

Formulation. Each of the ``m`` segments ``j`` of the quarter ``S -> A`` is mapped onto
``x in [0, 1]`` (``dy/dx = L_j f(y)``) and the segments are stacked into one ODE system of
``14 m`` components: per segment the 13 rod unknowns

    y = [N1, N2, N3, k1, k2, k3, p1, p2, p3, q0, q1, q2, q3]

plus one energy quadrature ``u' = L_j (alpha (k1 - k1_0)^2 + beta k2^2 + k3^2) / 2`` with
``u(0) = 0`` (so ``U_bar = 4 sum_j u_j(1)``). With ``M1 = alpha (k1 - k1_0)``,
``M2 = beta k2``, ``M3 = k3``:

    N1' = N2 k3 - N3 k2           alpha k1' = (beta - 1) k2 k3 + N2
    N2' = N3 k1 - N1 k3           beta  k2' = (1 - alpha) k1 k3 + alpha k1_0 k3 - N1
    N3' = N1 k2 - N2 k1                 k3' = (alpha - beta) k1 k2 - alpha k1_0 k2
    p'  = e3 = 2 (q1 q3 + q0 q2, q2 q3 - q0 q1, q0^2 + q3^2 - 1/2)
    q'  = q * (0, k) / 2   (SPEC 3)

Boundary conditions (``14 m`` of them, all linear in ``ya``, ``yb``):

* symmetric end ``S`` (segment 0 at ``x = 0``): ``N = 0``, ``p1 = p3 = 0``, ``k3 = 0``,
  ``q1 = q2 = 0`` (8);
* joints (segment ``j`` at ``x = 1`` to ``j + 1`` at ``x = 0``): all 13 rod components
  continuous except ``k1``, of which ``k1 - k1_0`` is continuous (``13 (m - 1)``);
* loading end ``A`` (segment ``m - 1`` at ``x = 1``): ``p2 = 0`` and
  ``q = (sqrt2/2) (cos(theta/2), cos(theta/2), sin(theta/2), -sin(theta/2))`` (5);
* energies: ``u_j(0) = 0`` (``m``).

Path following: natural parameter stepping in ``theta`` (``steps`` equal steps from 0 to
``theta_end``), each ``solve_bvp`` call starting from the previous solution (mesh and
values). No pseudo-arclength: a turning point in ``theta`` would stop it, and the failure
is reported (``failed_at``), not hidden.

Jacobians: ``jacobian="analytic"`` (default) passes the analytic, vectorized ``fun_jac``
and the constant ``bc_jac`` (that is the faster, i.e. the more demanding, baseline);
``jacobian="fd"`` leaves both to ``solve_bvp``'s internal finite differences.

Also here: :func:`quarter_residual_numpy`, a pure-numpy transcription of ringfold's
multiple-shooting residual (same RK4 steps), and :func:`fd_jacobian`, the plain
finite-difference Jacobian of it (``13 m + 1`` residual evaluations), the baseline for
ringfold's analytic variational Jacobian.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_bvp

from ringfold.geometry import Ring
from ringfold.rod.model import QuarterRodProblem
from ringfold.section import Material, Section, Stiffness

__all__ = ["BaselineResult", "fd_jacobian", "flat_guess", "quarter_residual_numpy", "solve_baseline"]

NS = 14  # components per segment: 13 rod unknowns + energy quadrature u
IK1, IK3, IP2, IQ0, IU = 3, 5, 7, 9, 13


def loading_quaternion(theta: float) -> np.ndarray:
    """Prescribed quaternion at the loading end ``A`` (SPEC 3)."""
    c, s = math.cos(0.5 * theta), math.sin(0.5 * theta)
    return math.sqrt(0.5) * np.array([c, c, s, -s])


# --------------------------------------------------------------------------------------
# right-hand side of one (or all stacked) segments, vectorized over mesh points
# --------------------------------------------------------------------------------------
def rod_rhs(Y: np.ndarray, k10: np.ndarray, alpha: float, beta: float) -> np.ndarray:
    """``dY/ds`` for states ``Y`` of shape ``(m, 14, ...)`` with natural curvatures ``k10`` (m,)."""
    N1, N2, N3, k1, k2, k3, p1, p2, p3, q0, q1, q2, q3, _u = (Y[:, i] for i in range(NS))
    kn = k10.reshape((-1,) + (1,) * (Y.ndim - 2))
    dY = np.empty_like(Y)
    dY[:, 0] = N2 * k3 - N3 * k2
    dY[:, 1] = N3 * k1 - N1 * k3
    dY[:, 2] = N1 * k2 - N2 * k1
    dY[:, 3] = ((beta - 1.0) * k2 * k3 + N2) / alpha
    dY[:, 4] = ((1.0 - alpha) * k1 * k3 + alpha * kn * k3 - N1) / beta
    dY[:, 5] = (alpha - beta) * k1 * k2 - alpha * kn * k2
    dY[:, 6] = 2.0 * (q1 * q3 + q0 * q2)
    dY[:, 7] = 2.0 * (q2 * q3 - q0 * q1)
    dY[:, 8] = 2.0 * (q0 * q0 + q3 * q3 - 0.5)
    dY[:, 9] = 0.5 * (-q1 * k1 - q2 * k2 - q3 * k3)
    dY[:, 10] = 0.5 * (q0 * k1 - q3 * k2 + q2 * k3)
    dY[:, 11] = 0.5 * (q3 * k1 + q0 * k2 - q1 * k3)
    dY[:, 12] = 0.5 * (-q2 * k1 + q1 * k2 + q0 * k3)
    m1 = k1 - kn
    dY[:, 13] = 0.5 * (alpha * m1 * m1 + beta * k2 * k2 + k3 * k3)
    return dY


def rod_rhs_jac(Y: np.ndarray, k10: np.ndarray, alpha: float, beta: float) -> np.ndarray:
    """``d f / d y`` of :func:`rod_rhs`: shape ``(m, 14, 14, M)`` for ``Y`` of shape ``(m, 14, M)``."""
    N1, N2, N3, k1, k2, k3, p1, p2, p3, q0, q1, q2, q3, _u = (Y[:, i] for i in range(NS))
    kn = k10[:, None]
    J = np.zeros((Y.shape[0], NS, NS, Y.shape[2]))
    ia, ib = 1.0 / alpha, 1.0 / beta
    # N' = N x k  (components)
    J[:, 0, 1], J[:, 0, 2], J[:, 0, 4], J[:, 0, 5] = k3, -k2, -N3, N2
    J[:, 1, 0], J[:, 1, 2], J[:, 1, 3], J[:, 1, 5] = -k3, k1, N3, -N1
    J[:, 2, 0], J[:, 2, 1], J[:, 2, 3], J[:, 2, 4] = k2, -k1, -N2, N1
    # curvatures
    J[:, 3, 1] = ia
    J[:, 3, 4] = (beta - 1.0) * k3 * ia
    J[:, 3, 5] = (beta - 1.0) * k2 * ia
    J[:, 4, 0] = -ib
    J[:, 4, 3] = (1.0 - alpha) * k3 * ib
    J[:, 4, 5] = ((1.0 - alpha) * k1 + alpha * kn) * ib
    J[:, 5, 3] = (alpha - beta) * k2
    J[:, 5, 4] = (alpha - beta) * k1 - alpha * kn
    # p' = e3(q)
    J[:, 6, 9], J[:, 6, 10], J[:, 6, 11], J[:, 6, 12] = 2 * q2, 2 * q3, 2 * q0, 2 * q1
    J[:, 7, 9], J[:, 7, 10], J[:, 7, 11], J[:, 7, 12] = -2 * q1, -2 * q0, 2 * q3, 2 * q2
    J[:, 8, 9], J[:, 8, 12] = 4 * q0, 4 * q3
    # q' = q * (0, k) / 2
    J[:, 9, 3], J[:, 9, 4], J[:, 9, 5] = -0.5 * q1, -0.5 * q2, -0.5 * q3
    J[:, 9, 10], J[:, 9, 11], J[:, 9, 12] = -0.5 * k1, -0.5 * k2, -0.5 * k3
    J[:, 10, 3], J[:, 10, 4], J[:, 10, 5] = 0.5 * q0, -0.5 * q3, 0.5 * q2
    J[:, 10, 9], J[:, 10, 11], J[:, 10, 12] = 0.5 * k1, 0.5 * k3, -0.5 * k2
    J[:, 11, 3], J[:, 11, 4], J[:, 11, 5] = 0.5 * q3, 0.5 * q0, -0.5 * q1
    J[:, 11, 9], J[:, 11, 10], J[:, 11, 12] = 0.5 * k2, -0.5 * k3, 0.5 * k1
    J[:, 12, 3], J[:, 12, 4], J[:, 12, 5] = -0.5 * q2, 0.5 * q1, 0.5 * q0
    J[:, 12, 9], J[:, 12, 10], J[:, 12, 11] = 0.5 * k3, 0.5 * k2, -0.5 * k1
    # energy density
    J[:, 13, 3], J[:, 13, 4], J[:, 13, 5] = alpha * (k1 - kn), beta * k2, k3
    return J


# --------------------------------------------------------------------------------------
# initial guess: the flat, stress-free quarter (exact solution at theta = 0)
# --------------------------------------------------------------------------------------
def flat_guess(problem: QuarterRodProblem, x: np.ndarray) -> np.ndarray:
    """Flat-ring states ``(14 m, len(x))`` along every segment from ``deployed_guess()``.

    On the deployed ring ``N = 0``, ``k = (k1_0, 0, 0)`` and the frame turns about ``E1``
    by the heading ``psi``: ``q = (cos(psi/2), sin(psi/2), 0, 0)``; positions follow arcs.
    """
    X0 = problem.deployed_guess().reshape(problem.m, 13)
    out = np.zeros((problem.m, NS, len(x)))
    for j, (L, k) in enumerate(zip(problem.lengths, problem.k10)):
        y0, z0 = X0[j, 7], X0[j, 8]
        psi0 = 2.0 * math.atan2(X0[j, 10], X0[j, 9])
        s = L * x
        psi = psi0 + k * s
        if abs(k) * L < 1e-12:
            y, z = y0 - s * math.sin(psi0), z0 + s * math.cos(psi0)
        else:
            y = y0 + (np.cos(psi) - math.cos(psi0)) / k
            z = z0 + (np.sin(psi) - math.sin(psi0)) / k
        out[j, 3] = k
        out[j, 7], out[j, 8] = y, z
        out[j, 9], out[j, 10] = np.cos(0.5 * psi), np.sin(0.5 * psi)
    return out.reshape(problem.m * NS, len(x))


# --------------------------------------------------------------------------------------
# the stacked BVP
# --------------------------------------------------------------------------------------
class _StackedBVP:
    """``fun``, ``fun_jac``, ``bc``, ``bc_jac`` of the stacked quarter for ``solve_bvp``."""

    def __init__(self, problem: QuarterRodProblem):
        self.m = problem.m
        self.L = problem.lengths.astype(float)
        self.k10 = problem.k10.astype(float)
        self.alpha, self.beta = problem.alpha, problem.beta
        self.theta = 0.0
        self.nfev = 0
        self.njev = 0
        n = NS * self.m
        # all boundary conditions are linear: bc = Ba ya + Bb yb - c(theta)
        Ba, Bb, c_const = np.zeros((n, n)), np.zeros((n, n)), np.zeros(n)
        row = 0
        for comp in (0, 1, 2, 6, 8, 5, 10, 11):  # S: N = 0, p1 = p3 = 0, k3 = 0, q1 = q2 = 0
            Ba[row, comp] = 1.0
            row += 1
        for j in range(self.m - 1):              # joints
            for i in range(13):
                Bb[row, NS * j + i] = 1.0
                Ba[row, NS * (j + 1) + i] = -1.0
                if i == IK1:                     # k1 - k1_0 continuous
                    c_const[row] = self.k10[j] - self.k10[j + 1]
                row += 1
        last = NS * (self.m - 1)
        Bb[row, last + IP2] = 1.0                # A: p2 = 0
        row += 1
        self._q_rows = slice(row, row + 4)
        for i in range(4):                       # A: q = q_A(theta)
            Bb[row, last + IQ0 + i] = 1.0
            row += 1
        for j in range(self.m):                  # u_j(0) = 0
            Ba[row, NS * j + IU] = 1.0
            row += 1
        assert row == n
        self.Ba, self.Bb, self.c_const = Ba, Bb, c_const

    def fun(self, x, y):
        self.nfev += 1
        Y = y.reshape(self.m, NS, -1)
        dY = rod_rhs(Y, self.k10, self.alpha, self.beta) * self.L[:, None, None]
        return dY.reshape(y.shape)

    def fun_jac(self, x, y):
        self.njev += 1
        Y = y.reshape(self.m, NS, -1)
        blocks = rod_rhs_jac(Y, self.k10, self.alpha, self.beta) * self.L[:, None, None, None]
        n = NS * self.m
        J = np.zeros((n, n, y.shape[1]))
        for j in range(self.m):
            J[NS * j:NS * (j + 1), NS * j:NS * (j + 1)] = blocks[j]
        return J

    def _c(self):
        c = self.c_const.copy()
        c[self._q_rows] = loading_quaternion(self.theta)
        return c

    def bc(self, ya, yb):
        return self.Ba @ ya + self.Bb @ yb - self._c()

    def bc_jac(self, ya, yb):
        return self.Ba, self.Bb


@dataclass(frozen=True)
class BaselineResult:
    """Path of the baseline, one entry per converged ``theta``.

    Iterating yields ``theta, M_bar, U_bar`` (``theta, M_bar, U_bar = solve_baseline(ring)``).
    """

    theta: np.ndarray
    moment_bar: np.ndarray      # -k3 at the loading end A
    energy_bar: np.ndarray      # 4 sum_j u_j(1), the whole ring
    nodes: np.ndarray           # mesh size of each converged solve
    quaternion_norm_error: np.ndarray  # max | |q| - 1 | over the mesh, per solve
    completed: bool
    failed_at: float | None     # theta of the first failed solve (None if none)
    message: str
    nfev: int
    njev: int
    wall_seconds: float
    solves: list = field(default_factory=list, repr=False)  # scipy results (keep_solutions=True)

    def __iter__(self):
        return iter((self.theta, self.moment_bar, self.energy_bar))


def solve_baseline(ring: Ring, section: Section = Section(), material: Material = Material(), *,
                   steps: int = 64, theta_end: float = math.pi, tol: float = 1e-6, nodes: int = 20,
                   jacobian: str = "analytic", max_nodes: int = 5000,
                   keep_solutions: bool = False) -> BaselineResult:
    """Fold ``ring`` with ``solve_bvp`` and natural stepping in ``theta`` (see module docstring).

    Parameters
    ----------
    ring
        A ring with two mirror symmetries (as for ringfold's rod model).
    section, material
        Give ``alpha``, ``beta`` through :class:`ringfold.section.Stiffness`.
    steps
        Number of equal ``theta`` steps from 0 to ``theta_end`` (``steps + 1`` solves,
        the first at ``theta = 0``).
    tol
        ``solve_bvp`` tolerance (collocation residual; ``bc_tol`` is the same).
    nodes
        Initial mesh size on ``[0, 1]``.
    jacobian
        ``"analytic"``: pass ``fun_jac`` and ``bc_jac``; ``"fd"``: let ``solve_bvp``
        estimate both by finite differences.
    """
    if jacobian not in ("analytic", "fd"):
        raise ValueError(f"jacobian must be 'analytic' or 'fd', got {jacobian!r}")
    stiffness = Stiffness(section, material)
    problem = QuarterRodProblem(ring, stiffness.alpha, stiffness.beta)
    bvp = _StackedBVP(problem)
    m = problem.m
    last = NS * (m - 1)
    x = np.linspace(0.0, 1.0, nodes)
    y = flat_guess(problem, x)
    kwargs = dict(tol=tol, max_nodes=max_nodes)
    if jacobian == "analytic":
        kwargs.update(fun_jac=bvp.fun_jac, bc_jac=bvp.bc_jac)
    thetas = np.linspace(0.0, theta_end, steps + 1)
    th, M, U, nn, qerr, sols = [], [], [], [], [], []
    failed_at, message = None, f"reached theta = {theta_end:.6g}"
    start = time.perf_counter()
    for theta in thetas:
        bvp.theta = float(theta)
        sol = solve_bvp(bvp.fun, bvp.bc, x, y, **kwargs)
        if sol.status != 0:
            failed_at = float(theta)
            message = f"solve_bvp failed at theta = {theta:.6g} (status {sol.status}: {sol.message})"
            break
        x, y = sol.x, sol.y
        th.append(theta)
        M.append(-y[last + IK3, -1])
        U.append(4.0 * sum(y[NS * j + IU, -1] for j in range(m)))
        nn.append(len(x))
        Y = y.reshape(m, NS, -1)
        qerr.append(float(np.max(np.abs(np.linalg.norm(Y[:, IQ0:IQ0 + 4], axis=1) - 1.0))))
        if keep_solutions:
            sols.append(sol)
    wall = time.perf_counter() - start
    return BaselineResult(np.array(th), np.array(M), np.array(U), np.array(nn, dtype=int), np.array(qerr),
                          failed_at is None, failed_at, message, bvp.nfev, bvp.njev, wall, sols)


# --------------------------------------------------------------------------------------
# pure-numpy residual of ringfold's multiple-shooting system, and its FD Jacobian
# --------------------------------------------------------------------------------------
def quarter_residual_numpy(problem: QuarterRodProblem, X: np.ndarray, theta: float) -> np.ndarray:
    """ringfold's shooting residual ``R(X, theta)`` ('force-free' end), in plain numpy.

    Same RK4 scheme and step counts (``problem.nsteps``) as ringfold's compiled kernel, so
    the two agree to rounding. ``X`` is ``(13 m,)`` or ``(13 m, k)``: columns are evaluated
    together (vectorized over ``k``); the result has the same trailing shape.
    """
    X = np.asarray(X, dtype=float)
    vec = X.ndim == 1
    Xc = X[:, None] if vec else X
    m, k = problem.m, Xc.shape[1]
    ends = np.empty((m, NS, k))
    for j in range(m):
        y = np.zeros((1, NS, k))
        y[0, :13] = Xc[13 * j:13 * j + 13]
        kn = problem.k10[j:j + 1]
        h = problem.lengths[j] / problem.nsteps[j]
        for _ in range(int(problem.nsteps[j])):
            a = rod_rhs(y, kn, problem.alpha, problem.beta)
            b = rod_rhs(y + 0.5 * h * a, kn, problem.alpha, problem.beta)
            c = rod_rhs(y + 0.5 * h * b, kn, problem.alpha, problem.beta)
            d = rod_rhs(y + h * c, kn, problem.alpha, problem.beta)
            y = y + (h / 6.0) * (a + 2.0 * b + 2.0 * c + d)
        ends[j] = y[0]
    R = np.empty((13 * m, k))
    R[0:8] = Xc[[0, 1, 2, 6, 8, 5, 10, 11]]
    row = 8
    for j in range(m - 1):
        R[row:row + 13] = ends[j, :13] - Xc[13 * (j + 1):13 * (j + 2)]
        R[row + IK1] += problem.k10[j + 1] - problem.k10[j]
        row += 13
    R[row] = ends[m - 1, IP2]
    R[row + 1:row + 5] = ends[m - 1, IQ0:IQ0 + 4] - loading_quaternion(theta)[:, None]
    return R[:, 0] if vec else R


def fd_jacobian(problem: QuarterRodProblem, X: np.ndarray, theta: float, *, batched: bool = False):
    """Forward-difference ``dR/dX`` and ``dR/dtheta``: ``13 m + 1`` residual evaluations.

    ``batched=False`` calls the residual once per column (the plain way); ``batched=True``
    evaluates all ``13 m + 1`` perturbed points in one vectorized call.
    """
    X = np.asarray(X, dtype=float)
    n = X.size
    hx = np.sqrt(np.finfo(float).eps) * np.maximum(1.0, np.abs(X))
    ht = np.sqrt(np.finfo(float).eps) * max(1.0, abs(theta))
    if batched:
        P = np.repeat(X[:, None], n + 1, axis=1)
        P[np.arange(n), np.arange(n) + 1] += hx
        R = quarter_residual_numpy(problem, P, theta)
        R0 = R[:, 0]
        J = (R[:, 1:] - R0[:, None]) / hx
        Jt = (quarter_residual_numpy(problem, X, theta + ht) - R0) / ht  # theta enters only the BCs
        return R0, J, Jt
    R0 = quarter_residual_numpy(problem, X, theta)
    J = np.empty((R0.size, n))
    for i in range(n):
        Xp = X.copy()
        Xp[i] += hx[i]
        J[:, i] = (quarter_residual_numpy(problem, Xp, theta) - R0) / hx[i]
    Jt = (quarter_residual_numpy(problem, X, theta + ht) - R0) / ht
    return R0, J, Jt


if __name__ == "__main__":  # quick self-check: python benchmarks/baseline_solve_bvp.py
    from ringfold.geometry import PolygonRing

    ring = PolygonRing(6, 0.0)
    res = solve_baseline(ring)
    alpha = Stiffness(Section(), Material()).alpha
    exact = 8 * math.pi**2 * alpha / (ring.length / ring.R0)
    print(res.message, f"in {res.wall_seconds:.3f} s; nodes {res.nodes.min()}..{res.nodes.max()}, "
          f"nfev {res.nfev}, njev {res.njev}")
    i = int(np.argmax(res.moment_bar))
    print(f"peak M_bar {res.moment_bar[i]:.6f} at theta {res.theta[i]:.4f}; "
          f"U_bar(pi) {res.energy_bar[-1]:.8f} vs exact {exact:.8f}")
