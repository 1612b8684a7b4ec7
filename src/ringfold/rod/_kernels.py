"""Compiled kernels of the normalized Kirchhoff rod equations (SPEC section 3).

State of one segment, normalized with ``R0`` and ``GJ`` (``s`` is ``s / R0``)::

    y = [N1, N2, N3, k1, k2, k3, p1, p2, p3, q0, q1, q2, q3, u]
         0   1   2   3   4   5   6   7   8   9   10  11  12  13

``u`` is the strain energy accumulated from the segment's start (a quadrature that
feeds back into nothing). With ``M1 = alpha (k1 - k1_0)``, ``M2 = beta k2``, ``M3 = k3``
the moment balance gives the first-order curvature equations

    alpha k1' = (beta - 1) k2 k3 + N2
    beta  k2' = (1 - alpha) k1 k3 + alpha k1_0 k3 - N1
          k3' = (alpha - beta) k1 k2 - alpha k1_0 k2

(from ``M1' = M2 k3 - M3 k2 + N2`` etc. with constant ``k1_0`` on a segment).
The variational equations ``Phi' = (df/dy) Phi`` are integrated with the same explicit
RK4 scheme, so ``Phi`` is the exact derivative of the discrete map and Newton converges
quadratically to the discrete solution.

Arrays are copied and combined in explicit loops, never by slice assignment
(``y[:n] = y0``) or array expressions: numba compiles its broadcasting machinery into
every kernel that has one, seconds of the first run's compile (``benchmarks/README.md``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..dense import chord_update

NSTATE = 13  # unknowns per segment (u is not one)
WIDTH = NSTATE + 1  # a stored state: the unknowns and u
IDX_K1, IDX_K3, IDX_P2, IDX_Q0, IDX_U = 3, 5, 7, 9, 13
#: Column blocks of a state: internal force, curvatures, position, quaternion.
N_SLICE, K_SLICE, P_SLICE, Q_SLICE = slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 13)


@njit(cache=True, fastmath=False)
def _rhs(y, k10, alpha, beta, dy):
    N1, N2, N3 = y[0], y[1], y[2]
    k1, k2, k3 = y[3], y[4], y[5]
    q0, q1, q2, q3 = y[9], y[10], y[11], y[12]
    dy[0] = N2 * k3 - N3 * k2
    dy[1] = N3 * k1 - N1 * k3
    dy[2] = N1 * k2 - N2 * k1
    dy[3] = ((beta - 1.0) * k2 * k3 + N2) / alpha
    dy[4] = ((1.0 - alpha) * k1 * k3 + alpha * k10 * k3 - N1) / beta
    dy[5] = (alpha - beta) * k1 * k2 - alpha * k10 * k2
    dy[6] = 2.0 * (q1 * q3 + q0 * q2)
    dy[7] = 2.0 * (q2 * q3 - q0 * q1)
    dy[8] = 2.0 * (q0 * q0 + q3 * q3 - 0.5)
    dy[9] = 0.5 * (-q1 * k1 - q2 * k2 - q3 * k3)
    dy[10] = 0.5 * (q0 * k1 - q3 * k2 + q2 * k3)
    dy[11] = 0.5 * (q3 * k1 + q0 * k2 - q1 * k3)
    dy[12] = 0.5 * (-q2 * k1 + q1 * k2 + q0 * k3)
    m1 = k1 - k10
    dy[13] = 0.5 * (alpha * m1 * m1 + beta * k2 * k2 + k3 * k3)


@njit(cache=True, fastmath=False)
def _rhs_var(y, P, k10, alpha, beta, dy, dP):
    """Right-hand side and its action on the sensitivity matrix ``P`` (14 x ncol)."""
    _rhs(y, k10, alpha, beta, dy)
    N1, N2, N3 = y[0], y[1], y[2]
    k1, k2, k3 = y[3], y[4], y[5]
    q0, q1, q2, q3 = y[9], y[10], y[11], y[12]
    ia, ib = 1.0 / alpha, 1.0 / beta
    a3k2 = (beta - 1.0) * k3 * ia
    a3k3 = (beta - 1.0) * k2 * ia
    a4k1 = (1.0 - alpha) * k3 * ib
    a4k3 = ((1.0 - alpha) * k1 + alpha * k10) * ib
    a5k1 = (alpha - beta) * k2
    a5k2 = (alpha - beta) * k1 - alpha * k10
    m1 = alpha * (k1 - k10)
    bk2 = beta * k2
    for c in range(P.shape[1]):
        PN1, PN2, PN3 = P[0, c], P[1, c], P[2, c]
        Pk1, Pk2, Pk3 = P[3, c], P[4, c], P[5, c]
        Pq0, Pq1, Pq2, Pq3 = P[9, c], P[10, c], P[11, c], P[12, c]
        dP[0, c] = k3 * PN2 - k2 * PN3 - N3 * Pk2 + N2 * Pk3
        dP[1, c] = k1 * PN3 - k3 * PN1 + N3 * Pk1 - N1 * Pk3
        dP[2, c] = k2 * PN1 - k1 * PN2 + N1 * Pk2 - N2 * Pk1
        dP[3, c] = a3k2 * Pk2 + a3k3 * Pk3 + ia * PN2
        dP[4, c] = a4k1 * Pk1 + a4k3 * Pk3 - ib * PN1
        dP[5, c] = a5k1 * Pk1 + a5k2 * Pk2
        dP[6, c] = 2.0 * (q2 * Pq0 + q3 * Pq1 + q0 * Pq2 + q1 * Pq3)
        dP[7, c] = 2.0 * (-q1 * Pq0 - q0 * Pq1 + q3 * Pq2 + q2 * Pq3)
        dP[8, c] = 4.0 * (q0 * Pq0 + q3 * Pq3)
        dP[9, c] = 0.5 * (-k1 * Pq1 - k2 * Pq2 - k3 * Pq3 - q1 * Pk1 - q2 * Pk2 - q3 * Pk3)
        dP[10, c] = 0.5 * (k1 * Pq0 - k2 * Pq3 + k3 * Pq2 + q0 * Pk1 - q3 * Pk2 + q2 * Pk3)
        dP[11, c] = 0.5 * (k1 * Pq3 + k2 * Pq0 - k3 * Pq1 + q3 * Pk1 + q0 * Pk2 - q1 * Pk3)
        dP[12, c] = 0.5 * (-k1 * Pq2 + k2 * Pq1 + k3 * Pq0 - q2 * Pk1 + q1 * Pk2 + q0 * Pk3)
        dP[13, c] = m1 * Pk1 + bk2 * Pk2 + k3 * Pk3


@njit(cache=True, fastmath=False)
def integrate_segment(y0, k10, length, nsteps, alpha, beta, y_end, P_end):
    """RK4 over one segment of normalized ``length`` from ``y0`` (``NSTATE`` values, ``u = 0``).

    Writes the end state (``WIDTH``) into ``y_end`` and ``d y_end / d y0`` (``WIDTH x NSTATE``) into
    ``P_end``.
    """
    n = WIDTH
    y = np.zeros(n)
    for i in range(NSTATE):
        y[i] = y0[i]
    P = np.zeros((n, NSTATE))
    for i in range(NSTATE):
        P[i, i] = 1.0
    h = length / nsteps
    k1y = np.empty(n); k2y = np.empty(n); k3y = np.empty(n); k4y = np.empty(n)
    k1P = np.empty((n, NSTATE)); k2P = np.empty((n, NSTATE)); k3P = np.empty((n, NSTATE)); k4P = np.empty((n, NSTATE))
    ys = np.empty(n); Ps = np.empty((n, NSTATE))
    for _ in range(nsteps):
        _rhs_var(y, P, k10, alpha, beta, k1y, k1P)
        for i in range(n):
            ys[i] = y[i] + 0.5 * h * k1y[i]
            for c in range(NSTATE):
                Ps[i, c] = P[i, c] + 0.5 * h * k1P[i, c]
        _rhs_var(ys, Ps, k10, alpha, beta, k2y, k2P)
        for i in range(n):
            ys[i] = y[i] + 0.5 * h * k2y[i]
            for c in range(NSTATE):
                Ps[i, c] = P[i, c] + 0.5 * h * k2P[i, c]
        _rhs_var(ys, Ps, k10, alpha, beta, k3y, k3P)
        for i in range(n):
            ys[i] = y[i] + h * k3y[i]
            for c in range(NSTATE):
                Ps[i, c] = P[i, c] + h * k3P[i, c]
        _rhs_var(ys, Ps, k10, alpha, beta, k4y, k4P)
        w = h / 6.0
        for i in range(n):
            y[i] += w * (k1y[i] + 2.0 * k2y[i] + 2.0 * k3y[i] + k4y[i])
            for c in range(NSTATE):
                P[i, c] += w * (k1P[i, c] + 2.0 * k2P[i, c] + 2.0 * k3P[i, c] + k4P[i, c])
    for i in range(n):
        y_end[i] = y[i]
        for c in range(NSTATE):
            P_end[i, c] = P[i, c]


@njit(cache=True, fastmath=False)
def segment_states(y0, k10, length, nsteps, alpha, beta, out):
    """RK4 over one segment without sensitivities: the states at its ``nsteps + 1`` nodes
    into the first rows of ``out`` (``WIDTH`` columns; ``u = 0`` at the start).

    The arithmetic of :func:`integrate_segment` on the state alone, so its last row is
    bitwise :func:`integrate_segment`'s ``y_end``, at about a tenth of the cost."""
    n = WIDTH
    y = np.zeros(n)
    for i in range(NSTATE):
        y[i] = y0[i]
    for i in range(n):
        out[0, i] = y[i]
    h = length / nsteps
    a = np.empty(n); b = np.empty(n); c = np.empty(n); d = np.empty(n); ys = np.empty(n)
    for step in range(nsteps):
        _rhs(y, k10, alpha, beta, a)
        for i in range(n):
            ys[i] = y[i] + 0.5 * h * a[i]
        _rhs(ys, k10, alpha, beta, b)
        for i in range(n):
            ys[i] = y[i] + 0.5 * h * b[i]
        _rhs(ys, k10, alpha, beta, c)
        for i in range(n):
            ys[i] = y[i] + h * c[i]
        _rhs(ys, k10, alpha, beta, d)
        w = h / 6.0
        for i in range(n):
            y[i] += w * (a[i] + 2.0 * b[i] + 2.0 * c[i] + d[i])
            out[step + 1, i] = y[i]


# Boundary-condition modes at the symmetric end (SPEC sections 3 and 7)
BC_FORCE_FREE = 0  # N = 0 there (equivalent on the symmetric path; no rank loss)
BC_LITERAL = 1     # N2 = 0 there and N1 = N2 = 0 at the loading point, as written in SPEC 3


@njit(cache=True, fastmath=False)
def loading_quaternion(theta, out, dout):
    """Prescribed ``q`` at the loading point and its derivative in ``theta`` (SPEC 3)."""
    r = np.sqrt(0.5)
    c, s = np.cos(0.5 * theta), np.sin(0.5 * theta)
    out[0] = r * c; out[1] = r * c; out[2] = r * s; out[3] = -r * s
    dout[0] = -0.5 * r * s; dout[1] = -0.5 * r * s; dout[2] = 0.5 * r * c; dout[3] = -0.5 * r * c


@njit(cache=True, fastmath=False)
def quarter_system(X, theta, lengths, k10s, nsteps, alpha, beta, bc_mode, R, J, Jtheta, obs, dobs):
    """Multiple-shooting residual of the symmetric quarter ring and its derivatives.

    ``X`` holds the ``NSTATE`` start values of each of the ``m`` segments. Writes the residual
    ``R`` (``NSTATE m``), ``J = dR/dX`` (``NSTATE m x NSTATE m``), ``Jtheta = dR/dtheta``, the observables
    ``obs = [M_bar, U_bar]`` (moment ``-k3`` at the loading point; energy of the whole
    ring, four quarters) and their gradients ``dobs`` (``2 x NSTATE m``).
    """
    m = lengths.shape[0]
    R[:] = 0.0
    J[:, :] = 0.0
    Jtheta[:] = 0.0
    dobs[:, :] = 0.0
    y_end = np.empty(WIDTH)
    P = np.empty((WIDTH, NSTATE))
    row = 0
    # symmetric end S: p1 = p3 = 0, k3 = 0, q1 = q2 = 0 and N = 0 (or N2 = 0)
    if bc_mode == BC_FORCE_FREE:
        comps = (0, 1, 2, 6, 8, 5, 10, 11)
    else:
        comps = (1, 6, 8, 5, 10, 11, -1, -1)
    for comp in comps:
        if comp >= 0:
            R[row] = X[comp]
            J[row, comp] = 1.0
            row += 1
    energy = 0.0
    qA = np.empty(4)
    dqA = np.empty(4)
    for j in range(m):
        col = NSTATE * j
        integrate_segment(X[col:col + NSTATE], k10s[j], lengths[j], nsteps[j], alpha, beta, y_end, P)
        energy += y_end[IDX_U]
        for c in range(NSTATE):
            dobs[1, col + c] = 4.0 * P[IDX_U, c]
        if j < m - 1:
            # joint: everything continuous except k1, of which k1 - k1_0 is continuous
            nxt = col + NSTATE
            for i in range(NSTATE):
                v = y_end[i] - X[nxt + i]
                if i == IDX_K1:
                    v += k10s[j + 1] - k10s[j]
                R[row + i] = v
                for c in range(NSTATE):
                    J[row + i, col + c] = P[i, c]
                J[row + i, nxt + i] = -1.0
            row += NSTATE
        else:
            loading_quaternion(theta, qA, dqA)
            if bc_mode == BC_LITERAL:
                for i in (0, 1):
                    R[row] = y_end[i]
                    for c in range(NSTATE):
                        J[row, col + c] = P[i, c]
                    row += 1
            R[row] = y_end[IDX_P2]
            for c in range(NSTATE):
                J[row, col + c] = P[IDX_P2, c]
            row += 1
            for i in range(4):
                R[row] = y_end[IDX_Q0 + i] - qA[i]
                for c in range(NSTATE):
                    J[row, col + c] = P[IDX_Q0 + i, c]
                Jtheta[row] = -dqA[i]
                row += 1
            obs[0] = -y_end[IDX_K3]
            for c in range(NSTATE):
                dobs[0, col + c] = -P[IDX_K3, c]
    obs[1] = 4.0 * energy


@njit(cache=True, fastmath=False)
def quarter_residual(X, theta, lengths, k10s, nsteps, alpha, beta, bc_mode, R):
    """The residual ``R`` of :func:`quarter_system` alone (no Jacobian, no observables):
    the same arithmetic, so the same values bit for bit."""
    m = lengths.shape[0]
    R[:] = 0.0
    longest = 0
    for j in range(m):
        longest = max(longest, nsteps[j])
    nodes = np.empty((longest + 1, WIDTH))  # a segment's states; its last row is the end state
    row = 0
    if bc_mode == BC_FORCE_FREE:
        comps = (0, 1, 2, 6, 8, 5, 10, 11)
    else:
        comps = (1, 6, 8, 5, 10, 11, -1, -1)
    for comp in comps:
        if comp >= 0:
            R[row] = X[comp]
            row += 1
    qA = np.empty(4)
    dqA = np.empty(4)
    for j in range(m):
        col = NSTATE * j
        segment_states(X[col:col + NSTATE], k10s[j], lengths[j], nsteps[j], alpha, beta, nodes)
        y_end = nodes[nsteps[j]]
        if j < m - 1:
            nxt = col + NSTATE
            for i in range(NSTATE):
                v = y_end[i] - X[nxt + i]
                if i == IDX_K1:
                    v += k10s[j + 1] - k10s[j]
                R[row + i] = v
            row += NSTATE
        else:
            loading_quaternion(theta, qA, dqA)
            if bc_mode == BC_LITERAL:
                for i in (0, 1):
                    R[row] = y_end[i]
                    row += 1
            R[row] = y_end[IDX_P2]
            row += 1
            for i in range(4):
                R[row] = y_end[IDX_Q0 + i] - qA[i]
                row += 1


@njit(cache=True, fastmath=False)
def quarter_chord(xp, lp, t, u, LU, piv, lengths, k10s, nsteps, alpha, beta, bc_mode, tolerance, max_iterations,
                  step_tolerance):
    """The continuation engine's chord iterates (``ringfold.continuation._chord_correct``) on
    :func:`quarter_residual`, in one compiled call: the same arithmetic in the same order, so
    the same iterates bit for bit. Returns ``(converged, x, theta, iterations, residual calls)``.

    numba's on-disk cache is stamped with this file only: after editing ``chord_update`` in
    ``ringfold/dense.py``, touch this file so that the cached copy is compiled again."""
    n = xp.shape[0]
    x = xp.copy()
    lam = lp
    r = np.empty(n)
    step = np.empty(n + 1)
    previous = math.inf
    for it in range(max_iterations + 1):
        quarter_residual(x, lam, lengths, k10s, nsteps, alpha, beta, bc_mode, r)
        rn, dmax = chord_update(LU, piv, t, u, x, lam, xp, lp, r, step)
        if not math.isfinite(rn):
            return False, x, lam, it, it + 1
        if rn <= tolerance:
            return True, x, lam, it, it + 1
        if it == max_iterations or (it >= 1 and rn > 0.5 * previous) or not math.isfinite(dmax):
            return False, x, lam, it, it + 1
        previous = rn
        for i in range(n):
            x[i] = x[i] + step[i]
        lam = lam + step[n]
        if it >= 1 and dmax <= step_tolerance:
            return True, x, lam, it + 1, it + 1
    return False, x, lam, max_iterations, max_iterations + 1


@njit(cache=True, fastmath=False)
def quarter_states_many(Xs, lengths, k10s, nsteps, alpha, beta):
    """States at every RK4 node of every segment for each row of ``Xs`` (``p x 13 m``),
    stacked segment after segment: ``(p, sum(nsteps + 1), WIDTH)``.

    Joints appear twice (end of one segment, start of the next) because ``k1`` jumps
    there; ``u`` restarts at zero on each segment.
    """
    p = Xs.shape[0]
    m = lengths.shape[0]
    total = 0
    for j in range(m):
        total += nsteps[j] + 1
    out = np.empty((p, total, WIDTH))
    for k in range(p):
        row = 0
        for j in range(m):
            segment_states(Xs[k, NSTATE * j:NSTATE * j + NSTATE], k10s[j], lengths[j], nsteps[j], alpha, beta,
                           out[k, row:row + nsteps[j] + 1])
            row += nsteps[j] + 1
    return out


@njit(cache=True, fastmath=False)
def full_ring_images(states, R0):
    """Points (m), frames and curvatures of the whole ring from quarter states (see
    :func:`ringfold.rod.solve.full_ring`, which documents the four mirror images).

    ``states`` is ``(p, nq, WIDTH)`` with the duplicated joint nodes removed. The ring has
    ``4 (nq - 1)`` nodes from ``A`` counterclockwise: ``A -> S'`` (mirror ``p2 -> -p2``,
    reversed), ``S' -> B`` (rotation by pi about ``E1``), ``B -> S`` (mirror ``p3 -> -p3``,
    reversed), ``S -> A`` (the quarter itself); each quarter without its last node.
    Frames have rows ``e1, e2, e3`` from the normalised quaternion, as
    :func:`ringfold.rotations.frames_from_quaternions`.
    """
    p, nq = states.shape[0], states.shape[1]
    q4 = nq - 1
    n = 4 * q4
    pts = np.empty((p, n, 3))
    frs = np.empty((p, n, 3, 3))
    kap = np.empty((p, n, 3))
    F = np.empty((3, 3))
    for a in range(p):
        for j in range(nq):
            y = states[a, j]
            qn = np.sqrt(y[9] * y[9] + y[10] * y[10] + y[11] * y[11] + y[12] * y[12])
            q0, q1, q2, q3 = y[9] / qn, y[10] / qn, y[11] / qn, y[12] / qn
            F[0, 0] = 2 * (q0 * q0 + q1 * q1 - 0.5); F[0, 1] = 2 * (q1 * q2 + q0 * q3); F[0, 2] = 2 * (q1 * q3 - q0 * q2)
            F[1, 0] = 2 * (q1 * q2 - q0 * q3); F[1, 1] = 2 * (q0 * q0 + q2 * q2 - 0.5); F[1, 2] = 2 * (q2 * q3 + q0 * q1)
            F[2, 0] = 2 * (q1 * q3 + q0 * q2); F[2, 1] = 2 * (q2 * q3 - q0 * q1); F[2, 2] = 2 * (q0 * q0 + q3 * q3 - 0.5)
            px, py, pz = y[6] * R0, y[7] * R0, y[8] * R0
            k1, k2, k3 = y[3], y[4], y[5]
            # quarter 1, A -> S': reversed mirror p2 -> -p2, node index q4 - j (drop j = 0)
            if j > 0:
                i = q4 - j
                pts[a, i, 0] = px; pts[a, i, 1] = -py; pts[a, i, 2] = pz
                for r in range(3):
                    fr = -1.0 if r == 2 else 1.0
                    frs[a, i, r, 0] = fr * F[r, 0]; frs[a, i, r, 1] = -fr * F[r, 1]; frs[a, i, r, 2] = fr * F[r, 2]
                kap[a, i, 0] = k1; kap[a, i, 1] = k2; kap[a, i, 2] = -k3
                # quarter 3, B -> S: reversed mirror p3 -> -p3
                i = 2 * q4 + q4 - j
                pts[a, i, 0] = px; pts[a, i, 1] = py; pts[a, i, 2] = -pz
                for r in range(3):
                    fr = -1.0 if r == 2 else 1.0
                    frs[a, i, r, 0] = fr * F[r, 0]; frs[a, i, r, 1] = fr * F[r, 1]; frs[a, i, r, 2] = -fr * F[r, 2]
                kap[a, i, 0] = k1; kap[a, i, 1] = k2; kap[a, i, 2] = -k3
            if j < q4:
                # quarter 2, S' -> B: rotation by pi about E1
                i = q4 + j
                pts[a, i, 0] = px; pts[a, i, 1] = -py; pts[a, i, 2] = -pz
                for r in range(3):
                    frs[a, i, r, 0] = F[r, 0]; frs[a, i, r, 1] = -F[r, 1]; frs[a, i, r, 2] = -F[r, 2]
                kap[a, i, 0] = k1; kap[a, i, 1] = k2; kap[a, i, 2] = k3
                # quarter 4, S -> A: the quarter itself
                i = 3 * q4 + j
                pts[a, i, 0] = px; pts[a, i, 1] = py; pts[a, i, 2] = pz
                for r in range(3):
                    frs[a, i, r, 0] = F[r, 0]; frs[a, i, r, 1] = F[r, 1]; frs[a, i, r, 2] = F[r, 2]
                kap[a, i, 0] = k1; kap[a, i, 1] = k2; kap[a, i, 2] = k3
    return pts, frs, kap
