"""Compiled energy, gradient and sparse Hessian of the discrete ring (SPEC section 5).

Unknowns, normalized with ``R0`` (lengths) and ``GJ`` (energies): per edge ``j`` a block
of seven values ``[x_j (3), q_j (4)]``: the position of node ``j`` (edge ``j`` runs from
node ``j`` to node ``j + 1``, cyclically) and the quaternion of the edge's material frame
(columns of ``R(q)`` are ``e1, e2, e3``, the SPEC 3 convention).

Energy of the ring (all terms polynomial in the unknowns, so the Hessian is exact and
short):

- bending and twisting at vertex ``i`` between edges ``a = i - 1`` and ``b = i``: the
  integrated curvature vector in the frame of ``a`` is ``K = 2 s_i vec(q_a^* q_b)``
  (``2 sin(psi/2)`` times the rotation axis; ``s_i = -1`` at the one vertex where the
  quaternion chain of a ring with odd turning number changes sign), and
  ``E_i = sum_c w_c (K_c - Kbar_c)^2 / 2`` with ``w = (alpha, beta, 1) / l_i``
  (``l_i`` the Voronoi length);
- stretching and shearing of edge ``j``: ``E_j = k_s |x_{j+1} - x_j - l_j e3(q_j)|^2 /
  (2 l_j)`` with the stiff axial stiffness ``k_s = EA R0^2 / GJ`` for both (nearly
  inextensible and unshearable); ``e3(q)`` is the homogeneous quadratic form (``|e3| =
  |q|^2``);
- a gauge term ``k_n (|q_j|^2 - 1)^2 / 2`` keeping the quaternions unit.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numba.extending import register_jitable

BLOCK = 7
HESS_PER_EDGE = 64 + 100


@register_jitable  # compiled into each caller once (as njit: once per literal nnz at each call site)
def _scatter(dofs, g_loc, H_loc, free, dfix, grad, rows, cols, vals, nnz, jtheta, into=False):
    """Add a local gradient/Hessian; split the Hessian into free-free COO entries, the
    free-fixed product with ``dfix`` (into ``jtheta``) and the fixed-fixed quadratic form.

    Zero entries are kept, so the COO pattern is the same at every evaluation. With
    ``into``, the free-free entries are summed straight into the values of the known
    pattern instead: ``vals[rows[k]] += h`` for the ``k``-th entry (``rows`` the map from
    COO entry to pattern value, ``cols`` unused)."""
    n = dofs.shape[0]
    quad = 0.0
    for m in range(n):
        dm = dofs[m]
        grad[dm] += g_loc[m]
        fm = free[dm]
        for k in range(n):
            dk = dofs[k]
            h = H_loc[m, k]
            fk = free[dk]
            if fm >= 0:
                if fk >= 0:
                    if into:
                        vals[rows[nnz]] += h
                    else:
                        rows[nnz] = fm
                        cols[nnz] = fk
                        vals[nnz] = h
                    nnz += 1
                else:
                    jtheta[fm] += h * dfix[dk]
            elif fk < 0:
                quad += dfix[dm] * h * dfix[dk]
    return nnz, quad


@njit(cache=True)
def assemble(X, Q, Kbar, wrap, inv_lvor, stiff, ell, k_s, k_n, free, dfix, rows, cols, vals, grad, jtheta, energies,
             into=False):
    """Energy terms, full gradient (7N) and the Hessian split by ``free``.

    ``free[d]`` is the index of global DOF ``d`` among the unknowns or -1 if prescribed;
    ``dfix`` holds ``d(prescribed values)/dtheta`` (zero elsewhere). Writes COO triplets
    of the free-free Hessian into ``rows, cols, vals`` (with ``into``: sums them into the
    zeroed values ``vals`` of the pattern known from an earlier call, ``rows`` mapping each
    triplet to its value, see :func:`_scatter`), ``jtheta = H_free,fixed dfix``,
    ``energies = [bending, twisting, stretching, gauge]``; returns ``(nnz, quad)`` with
    ``quad = dfix^T H_fixed,fixed dfix``.
    """
    N = X.shape[0]
    grad[:] = 0.0
    jtheta[:] = 0.0
    energies[:] = 0.0
    nnz = 0
    quad = 0.0
    dofs8 = np.empty(8, dtype=np.int64)
    g8 = np.empty(8)
    H8 = np.empty((8, 8))
    ga = np.empty((3, 4))
    gb = np.empty((3, 4))
    K = np.empty(3)
    for i in range(N):
        ia = i - 1 if i > 0 else N - 1
        ib = i
        a0, a1, a2, a3 = Q[ia, 0], Q[ia, 1], Q[ia, 2], Q[ia, 3]
        b0, b1, b2, b3 = Q[ib, 0], Q[ib, 1], Q[ib, 2], Q[ib, 3]
        s2 = 2.0 * wrap[i]
        K[0] = s2 * (a0 * b1 - a1 * b0 - a2 * b3 + a3 * b2)
        K[1] = s2 * (a0 * b2 - a2 * b0 - a3 * b1 + a1 * b3)
        K[2] = s2 * (a0 * b3 - a3 * b0 - a1 * b2 + a2 * b1)
        ga[0, 0] = s2 * b1; ga[0, 1] = -s2 * b0; ga[0, 2] = -s2 * b3; ga[0, 3] = s2 * b2
        gb[0, 0] = -s2 * a1; gb[0, 1] = s2 * a0; gb[0, 2] = s2 * a3; gb[0, 3] = -s2 * a2
        ga[1, 0] = s2 * b2; ga[1, 1] = s2 * b3; ga[1, 2] = -s2 * b0; ga[1, 3] = -s2 * b1
        gb[1, 0] = -s2 * a2; gb[1, 1] = -s2 * a3; gb[1, 2] = s2 * a0; gb[1, 3] = s2 * a1
        ga[2, 0] = s2 * b3; ga[2, 1] = -s2 * b2; ga[2, 2] = s2 * b1; ga[2, 3] = -s2 * b0
        gb[2, 0] = -s2 * a3; gb[2, 1] = s2 * a2; gb[2, 2] = -s2 * a1; gb[2, 3] = s2 * a0
        g8[:] = 0.0
        H8[:, :] = 0.0
        for c in range(3):
            w = stiff[c] * inv_lvor[i]
            d = K[c] - Kbar[i, c]
            e = 0.5 * w * d * d
            if c < 2:
                energies[0] += e
            else:
                energies[1] += e
            for m in range(4):
                g8[m] += w * d * ga[c, m]
                g8[4 + m] += w * d * gb[c, m]
                for k in range(4):
                    H8[m, k] += w * ga[c, m] * ga[c, k]
                    H8[4 + m, 4 + k] += w * gb[c, m] * gb[c, k]
                    H8[m, 4 + k] += w * ga[c, m] * gb[c, k]
            # mixed second derivatives of the bilinear K_c: d^2 K_c / da_m db_k = s2 * C_c[m, k]
            wd = w * d * s2
            if c == 0:
                H8[0, 5] += wd; H8[1, 4] -= wd; H8[2, 7] -= wd; H8[3, 6] += wd
            elif c == 1:
                H8[0, 6] += wd; H8[2, 4] -= wd; H8[3, 5] -= wd; H8[1, 7] += wd
            else:
                H8[0, 7] += wd; H8[3, 4] -= wd; H8[1, 6] -= wd; H8[2, 5] += wd
        for m in range(4):
            for k in range(4):
                H8[4 + k, m] = H8[m, 4 + k]
        for m in range(4):
            dofs8[m] = BLOCK * ia + 3 + m
            dofs8[4 + m] = BLOCK * ib + 3 + m
        nnz, qd = _scatter(dofs8, g8, H8, free, dfix, grad, rows, cols, vals, nnz, jtheta, into)
        quad += qd

    dofs10 = np.empty(10, dtype=np.int64)
    g10 = np.empty(10)
    H10 = np.empty((10, 10))
    D = np.empty((3, 4))
    v = np.empty(3)
    for j in range(N):
        jn = j + 1 if j + 1 < N else 0
        q0, q1, q2, q3 = Q[j, 0], Q[j, 1], Q[j, 2], Q[j, 3]
        L = ell[j]
        d3x = 2.0 * (q1 * q3 + q0 * q2)
        d3y = 2.0 * (q2 * q3 - q0 * q1)
        d3z = q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3
        v[0] = X[jn, 0] - X[j, 0] - L * d3x
        v[1] = X[jn, 1] - X[j, 1] - L * d3y
        v[2] = X[jn, 2] - X[j, 2] - L * d3z
        D[0, 0] = 2 * q2; D[0, 1] = 2 * q3; D[0, 2] = 2 * q0; D[0, 3] = 2 * q1
        D[1, 0] = -2 * q1; D[1, 1] = -2 * q0; D[1, 2] = 2 * q3; D[1, 3] = 2 * q2
        D[2, 0] = 2 * q0; D[2, 1] = -2 * q1; D[2, 2] = -2 * q2; D[2, 3] = 2 * q3
        kl = k_s / L
        energies[2] += 0.5 * kl * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
        g10[:] = 0.0
        H10[:, :] = 0.0
        for m in range(3):
            g10[m] = -kl * v[m]
            g10[3 + m] = kl * v[m]
            H10[m, m] = kl
            H10[3 + m, 3 + m] = kl
            H10[m, 3 + m] = -kl
            H10[3 + m, m] = -kl
        for k in range(4):
            g10[6 + k] = -k_s * (D[0, k] * v[0] + D[1, k] * v[1] + D[2, k] * v[2])
            for m in range(3):
                H10[m, 6 + k] = k_s * D[m, k]
                H10[6 + k, m] = k_s * D[m, k]
                H10[3 + m, 6 + k] = -k_s * D[m, k]
                H10[6 + k, 3 + m] = -k_s * D[m, k]
            for kk in range(4):
                H10[6 + k, 6 + kk] = k_s * L * (D[0, k] * D[0, kk] + D[1, k] * D[1, kk] + D[2, k] * D[2, kk])
        # - k_s sum_m v_m d^2 e3_m / dq^2
        vx, vy, vz = -2.0 * k_s * v[0], -2.0 * k_s * v[1], -2.0 * k_s * v[2]
        H10[6, 8] += vx; H10[8, 6] += vx; H10[7, 9] += vx; H10[9, 7] += vx
        H10[6, 7] -= vy; H10[7, 6] -= vy; H10[8, 9] += vy; H10[9, 8] += vy
        H10[6, 6] += vz; H10[7, 7] -= vz; H10[8, 8] -= vz; H10[9, 9] += vz
        # gauge: k_n (|q|^2 - 1)^2 / 2
        nq = q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3 - 1.0
        kn = k_n[j]
        energies[3] += 0.5 * kn * nq * nq
        qv = (q0, q1, q2, q3)
        for k in range(4):
            g10[6 + k] += 2.0 * kn * nq * qv[k]
            H10[6 + k, 6 + k] += 2.0 * kn * nq
            for kk in range(4):
                H10[6 + k, 6 + kk] += 4.0 * kn * qv[k] * qv[kk]
        for m in range(3):
            dofs10[m] = BLOCK * j + m
            dofs10[3 + m] = BLOCK * jn + m
        for k in range(4):
            dofs10[6 + k] = BLOCK * j + 3 + k
        nnz, qd = _scatter(dofs10, g10, H10, free, dfix, grad, rows, cols, vals, nnz, jtheta, into)
        quad += qd
    return nnz, quad


@njit(cache=True)
def vertex_curvatures(Q, wrap):
    """Integrated curvature vectors ``K_i`` (N, 3) at the vertices (frame of edge ``i-1``)."""
    N = Q.shape[0]
    out = np.empty((N, 3))
    for i in range(N):
        ia = i - 1 if i > 0 else N - 1
        a0, a1, a2, a3 = Q[ia, 0], Q[ia, 1], Q[ia, 2], Q[ia, 3]
        b0, b1, b2, b3 = Q[i, 0], Q[i, 1], Q[i, 2], Q[i, 3]
        s2 = 2.0 * wrap[i]
        out[i, 0] = s2 * (a0 * b1 - a1 * b0 - a2 * b3 + a3 * b2)
        out[i, 1] = s2 * (a0 * b2 - a2 * b0 - a3 * b1 + a1 * b3)
        out[i, 2] = s2 * (a0 * b3 - a3 * b0 - a1 * b2 + a2 * b1)
    return out


@njit(cache=True)
def sum_into_pattern(inverse, vals, nnz, m):
    """The ``m`` values of a fixed sparsity pattern from COO values: ``out[inverse[k]] +=
    vals[k]`` for the first ``nnz`` triplets (duplicates summed)."""
    out = np.zeros(m)
    for k in range(nnz):
        out[inverse[k]] += vals[k]
    return out


@njit(cache=True)
def union_pattern(indptr, indices, extra_cols, extra_rows):
    """The union of a CSC pattern (sorted rows per column) and extra entries (sorted by
    column, then row; unique; some may be in the pattern already), merged column by
    column: its ``indptr`` and ``indices`` (int32, as scipy's), the position in it of
    every entry of the pattern and of every extra entry."""
    n = indptr.shape[0] - 1
    nnz = indices.shape[0]
    m = extra_cols.shape[0]
    u_indices = np.empty(nnz + m, dtype=np.int32)
    u_indptr = np.empty(n + 1, dtype=np.int32)
    elastic_map = np.empty(nnz, dtype=np.int64)
    extra_map = np.empty(m, dtype=np.int64)
    p = 0
    q = 0
    for j in range(n):
        u_indptr[j] = p
        a = indptr[j]
        b = indptr[j + 1]
        while a < b or (q < m and extra_cols[q] == j):
            if q < m and extra_cols[q] == j and (a >= b or extra_rows[q] <= indices[a]):
                extra_map[q] = p
                if a < b and extra_rows[q] == indices[a]:  # already in the pattern
                    elastic_map[a] = p
                    a += 1
                u_indices[p] = extra_rows[q]
                q += 1
            else:
                elastic_map[a] = p
                u_indices[p] = indices[a]
                a += 1
            p += 1
    u_indptr[n] = p
    return u_indptr, u_indices[:p].copy(), elastic_map, extra_map


@njit(cache=True)
def sum_into_union(to_union, vals, elastic_map, elastic_values, m):
    """The ``m`` values of the union of the ring's and the contact's Hessian patterns: the
    contact triplets ``vals`` summed in order at ``to_union``, then the ring's values
    ``elastic_values`` added at ``elastic_map`` (distinct positions); the arithmetic of
    ``bincount`` followed by a fancy-index sum, in one pass each."""
    out = np.zeros(m)
    for k in range(to_union.shape[0]):
        out[to_union[k]] += vals[k]
    for k in range(elastic_map.shape[0]):
        out[elastic_map[k]] += elastic_values[k]
    return out
