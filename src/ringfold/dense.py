"""Compiled dense linear algebra of the continuation engine (:mod:`ringfold.continuation`).

Contract: the small dense systems the engine solves at every step of a problem with a
dense Jacobian (the rod's bordered ``(n + 1) x (n + 1)`` matrices, ``n`` about 50) in
numba-compiled code instead of per-call LAPACK wrappers: an LU factorisation with
partial pivoting that also returns the determinant's sign (:func:`_lu_factor`), its
solve (:func:`_lu_solve`), the bordered matrix's factorisation (:func:`_bordered_lu`),
one iterate of the engine's chord corrector (:func:`chord_update`, also the building
block of a problem's own compiled corrector), and the parity of a permutation (SuperLU's
determinant sign, :func:`_permutation_parity`).

The engine imports this module when it first solves, so that importing the engine's
data types (and :mod:`ringfold.results` with them) does not import numba.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["chord_update"]


@numba.njit(cache=True)
def _permutation_parity(perm: np.ndarray) -> int:
    """+1 for an even permutation, -1 for an odd one."""
    n = perm.shape[0]
    seen = np.zeros(n, dtype=np.bool_)
    parity = 1
    for i in range(n):
        if not seen[i]:
            j = i
            length = 0
            while not seen[j]:
                seen[j] = True
                j = perm[j]
                length += 1
            if length % 2 == 0:
                parity = -parity
    return parity


@numba.njit(cache=True)
def _lu_factor(A: np.ndarray):
    """In-place LU factorisation with partial pivoting of a square ``A`` (``P A = L U``).

    Returns the pivot rows ``piv`` (row ``k`` was swapped with ``piv[k]``, LAPACK style)
    and the sign of ``det(A)`` (0 if a pivot is exactly zero; the factorisation then
    stops there and must not be used for solving).
    """
    n = A.shape[0]
    piv = np.empty(n, dtype=np.int64)
    sign = 1
    for k in range(n):
        p = k
        amax = abs(A[k, k])
        for i in range(k + 1, n):
            v = abs(A[i, k])
            if v > amax:
                amax = v
                p = i
        piv[k] = p
        if amax == 0.0 or not np.isfinite(amax):
            for j in range(k + 1, n):
                piv[j] = j
            return piv, 0
        if p != k:
            sign = -sign
            for j in range(n):
                t = A[k, j]
                A[k, j] = A[p, j]
                A[p, j] = t
        d = A[k, k]
        if d < 0.0:
            sign = -sign
        inv = 1.0 / d
        for i in range(k + 1, n):
            f = A[i, k]
            if f != 0.0:
                f *= inv
                A[i, k] = f
                for j in range(k + 1, n):
                    A[i, j] -= f * A[k, j]
    return piv, sign


@numba.njit(cache=True)
def _lu_solve(LU: np.ndarray, piv: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve ``A x = b`` from :func:`_lu_factor`'s output."""
    n = LU.shape[0]
    x = b.copy()
    for k in range(n):
        p = piv[k]
        if p != k:
            t = x[k]
            x[k] = x[p]
            x[p] = t
    for i in range(n):
        acc = x[i]
        for j in range(i):
            acc -= LU[i, j] * x[j]
        x[i] = acc
    for i in range(n - 1, -1, -1):
        acc = x[i]
        for j in range(i + 1, n):
            acc -= LU[i, j] * x[j]
        x[i] = acc / LU[i, i]
    return x


@numba.njit(cache=True)
def _bordered_lu(J: np.ndarray, jl: np.ndarray, bx: np.ndarray, bl: float):
    """LU of ``[[J, jl], [bx^T, bl]]`` (built here): ``(LU, piv, sign of its determinant)``."""
    n = J.shape[0]
    A = np.empty((n + 1, n + 1))
    for i in range(n):
        for j in range(n):
            A[i, j] = J[i, j]
        A[i, n] = jl[i]
        A[n, i] = bx[i]
    A[n, n] = bl
    piv, sign = _lu_factor(A)
    return A, piv, sign


@numba.njit(cache=True)
def chord_update(LU, piv, t, u, x, lam, xp, lp, r, step_out):
    """One chord iterate in compiled code (also the building block of a problem's own compiled
    ``chord_correct``, see ``ringfold.continuation._chord_correct``): the corrector residual's max norm at ``(x, lam)``
    (``r = R(x, lam)`` given) and, written into ``step_out`` (``n + 1``), the update
    ``-(B + e_{n+1} u^T)^{-1} [r; g]`` (see ``ringfold.continuation._chord_correct``). Returns ``(max |[r; g]|, max |update|)``."""
    n = x.shape[0]
    g = 0.0
    for i in range(n):
        g += t[i] * (x[i] - xp[i])
    g += t[n] * (lam - lp)
    rn = abs(g)
    for i in range(n):
        a = abs(r[i])
        if a > rn or a != a:
            rn = a
    rhs = np.empty(n + 1)
    for i in range(n):
        rhs[i] = -r[i]
    rhs[n] = -g
    y = _lu_solve(LU, piv, rhs)
    uy = 0.0
    for i in range(n + 1):
        uy += u[i] * y[i]
    dmax = 0.0
    for i in range(n + 1):
        v = y[i] - t[i] * uy
        step_out[i] = v
        if abs(v) > dmax or v != v:
            dmax = abs(v)
    return rn, dmax
