"""LU of a sparse matrix whose rows and columns, renumbered, form a narrow band (physics-free).

Contract: :meth:`BandedLU.factor` takes a scipy CSC matrix ``J`` (``n x n``), optionally
a symmetric renumbering ``order`` (position ``i`` of the band holds unknown
``order[i]``) and a diagonal shift, and returns the banded LU with partial pivoting of
``P (J - shift I) P^T`` (LAPACK's ``dgbtrf``; Cholesky, ``dpbtrf``, for a matrix declared
symmetric where it is positive definite), or ``None`` when the renumbered matrix is wider
than :data:`BAND_LIMIT` on either side of the diagonal (the caller then uses a general
sparse LU). :meth:`BandedLU.solve` solves with ``J - shift I`` in the original
numbering; :attr:`BandedLU.det_sign` is the sign of its determinant (a symmetric
renumbering does not change it).

Why: the unknowns of a closed ring numbered along the ring give a banded Jacobian except
for the wrap-around that closes it; numbered ``0, N-1, 1, N-2, ...`` (:func:`folded_order`)
the same matrix is banded without exception, at about twice the bandwidth. A banded LU
of that matrix does the arithmetic a sparse LU would, without its bookkeeping, at a cost
linear in ``n``. (A numba transcription of ``dgbtf2``/``dgbtrs`` measured the same speed
at bandwidths of ten to twenty, so LAPACK's own routines are used.)

A symmetric positive definite matrix whose band is wide only in places (a ring pinched
by contact: 30-35 diagonals along most of the numbering, 50-90 at the pinches) is
factored in segments of rows, each by ``dpbtrf`` at its own bandwidth, coupled through
small dense blocks (:func:`_segmented_cholesky`); a numba envelope Cholesky with a
ninth of the flops was measured slower than LAPACK's blocked banded one at these sizes.

The module imports no ``scipy.sparse``; it reads the CSC arrays directly.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["BAND_LIMIT", "CHOLESKY_LIMIT", "BandedLU", "bandwidth", "folded_order", "load_kernels", "narrowest_order"]

#: Widest band (sub- or super-diagonals) factored here; a banded LU costs
#: ``~2 n kl (kl + ku)`` flops, which beyond this loses to a sparse LU that skips the
#: zeros inside the band.
BAND_LIMIT = 48

#: Widest band of a matrix declared symmetric for which a banded Cholesky
#: factorization (``~n kd^2`` flops) is still tried beyond :data:`BAND_LIMIT`; if the
#: matrix is not positive definite the caller gets ``None`` (a sparse LU) rather than a
#: wide banded LU. Measured on the contact Hessians of the folding hexagon (bands of
#: 50-70 after renumbering): 0.8 ms against 3-10 ms for SuperLU at 1669 unknowns.
CHOLESKY_LIMIT = 96

#: A symmetric matrix whose band is at least this wide is factored in segments of rows,
#: each at its own bandwidth (:func:`_segmented_cholesky`), where the cost model below
#: says that saves :data:`SEGMENT_GAIN`: a ring pinched by contact has a band of 30-35
#: along most of its numbering and of 50-90 at the pinches. Cost model (fitted to
#: ``dpbtrf`` on this project's Hessians, 1669-6709 unknowns): a row of bandwidth ``k``
#: costs ``ROW_COST + k^2``, a segment ``SEGMENT_COST`` more (its calls, coupling block
#: and fill); narrower segments lose LAPACK's blocking (below 32 diagonals ``dpbtrf``
#: runs unblocked), which is why narrow bands stay whole.
SEGMENT_MIN_BAND = 64
SEGMENT_GAIN = 1.25
ROW_COST = 800
SEGMENT_COST = 1_300_000


def folded_order(blocks: int, block: int = 1) -> np.ndarray:
    """The numbering ``0, N-1, 1, N-2, ...`` of ``N = blocks`` ring blocks of ``block``
    unknowns each, as a permutation of ``blocks * block`` unknowns (position -> unknown).

    Neighbours along the ring (including ``N-1`` and ``0``) end up at most two blocks
    apart, so a matrix coupling only neighbouring blocks becomes banded.
    """
    k = np.arange(blocks)
    order = np.empty(blocks, dtype=np.int64)
    order[0::2] = k[: (blocks + 1) // 2]
    order[1::2] = blocks - 1 - k[: blocks // 2]
    return (block * order[:, None] + np.arange(block)).ravel()


def bandwidth(indptr: np.ndarray, indices: np.ndarray, position: np.ndarray) -> tuple[int, int]:
    """``(kl, ku)``, sub- and super-diagonals, of the CSC pattern ``(indptr, indices)``
    with row and column ``i`` moved to ``position[i]``."""
    kl, ku = _bandwidth(np.asarray(indptr), np.asarray(indices), np.asarray(position, dtype=np.int64))
    return int(kl), int(ku)


@numba.njit(cache=True)
def _bandwidth(indptr, indices, position):
    """``(kl, ku)`` of the matrix with row/column ``i`` moved to ``position[i]``."""
    n = indptr.shape[0] - 1
    kl = 0
    ku = 0
    for j in range(n):
        pj = position[j]
        for k in range(indptr[j], indptr[j + 1]):
            d = position[indices[k]] - pj
            if d > kl:
                kl = d
            elif -d > ku:
                ku = -d
    return kl, ku


def narrowest_order(indptr: np.ndarray, indices: np.ndarray, starts: np.ndarray, couplings) -> tuple[np.ndarray, int]:
    """The reverse Cuthill-McKee numbering of the graph ``(indptr, indices)`` (CSR,
    symmetric, ``n`` nodes) started from each node of ``starts`` in turn, that gives the
    pattern ``couplings`` (``(indptr, indices)`` of the couplings that count, a superset of
    the graph's) the smallest bandwidth, :func:`bandwidth`'s larger side: ``(order,
    band)``, ``order[i]`` the node at position ``i``.

    Cuthill-McKee visits the graph breadth first and numbers each node's unvisited
    neighbours by increasing degree; the band is set by the widest level. Its usual start,
    a pseudo-peripheral node, can be a poor one: on a ring whose strands touch at two
    places (four strands between two junctions) a start in the middle of a strand makes
    levels six strands wide, a start at a junction four. A component not reached from the
    start is numbered from its first node on.
    """
    indptr = np.asarray(indptr, dtype=np.int64)
    indices = np.asarray(indices, dtype=np.int64)
    order, band = _narrowest_order(indptr, indices, np.asarray(starts, dtype=np.int64),
                                   np.asarray(couplings[0]), np.asarray(couplings[1]))  # as bandwidth() gets them
    return order, int(band)


@numba.njit(cache=True)
def _narrowest_order(indptr, indices, starts, c_indptr, c_indices):
    n = indptr.shape[0] - 1
    degree = np.empty(n, dtype=np.int64)
    for v in range(n):
        degree[v] = indptr[v + 1] - indptr[v]
    order = np.empty(n, dtype=np.int64)
    best = np.arange(n)
    best_band = n + 1
    seen = np.zeros(n, dtype=np.bool_)
    new = np.empty(n, dtype=np.int64)
    pos = np.empty(n, dtype=np.int64)
    for start in starts:
        seen[:] = False
        count = 0
        s = start
        while count < n:
            while seen[s]:
                s = s + 1 if s + 1 < n else 0
            order[count] = s
            seen[s] = True
            head = count
            count += 1
            while head < count:
                v = order[head]
                head += 1
                m = 0
                for p in range(indptr[v], indptr[v + 1]):
                    w = indices[p]
                    if not seen[w]:
                        seen[w] = True
                        new[m] = w
                        m += 1
                for a in range(1, m):  # insertion sort by (degree, node): few neighbours
                    w = new[a]
                    b = a - 1
                    while b >= 0 and (degree[new[b]] > degree[w] or (degree[new[b]] == degree[w] and new[b] > w)):
                        new[b + 1] = new[b]
                        b -= 1
                    new[b + 1] = w
                for a in range(m):
                    order[count] = new[a]
                    count += 1
        for i in range(n):  # reversed
            pos[order[i]] = n - 1 - i
        kl, ku = _bandwidth(c_indptr, c_indices, pos)
        band = max(kl, ku)
        if band < best_band:
            best_band = band
            for i in range(n):
                best[i] = order[n - 1 - i]
    return best, best_band


@numba.njit(cache=True)
def _fill_band(indptr, indices, data, position, kl, ku, shift, ab):
    """LAPACK band storage (``ab[kl + ku + i - j, j] = A[i, j]``) of the renumbered
    ``A - shift I``; duplicates are summed. Rows ``kl`` on are zeroed first (``dgbtrf``
    needs none of the first ``kl`` rows, its room for the fill of row interchanges). Each
    column is zeroed where it is filled, down its contiguous (Fortran) storage: a whole-array
    assignment walks ``ab`` row by row, across its columns, at about three times the cost."""
    n = indptr.shape[0] - 1
    diag = kl + ku
    rows = ab.shape[0]
    for j in range(n):
        pj = position[j]
        for i in range(kl, rows):
            ab[i, pj] = 0.0
        for k in range(indptr[j], indptr[j + 1]):
            ab[diag + position[indices[k]] - pj, pj] += data[k]
        ab[diag, pj] -= shift


@numba.njit(cache=True)
def _fill_lower_band(indptr, indices, data, position, kd, shift, ab):
    """LAPACK symmetric band storage, lower (``ab[i - j, j] = A[i, j]`` for ``j <= i <=
    j + kd``), of the renumbered ``A - shift I`` from the entries on and below its
    diagonal; duplicates are summed, the rest is zero (each column zeroed where it is filled,
    as in :func:`_fill_band`)."""
    n = indptr.shape[0] - 1
    for j in range(n):
        pj = position[j]
        for i in range(kd + 1):
            ab[i, pj] = 0.0
        for k in range(indptr[j], indptr[j + 1]):
            d = position[indices[k]] - pj
            if d >= 0:
                ab[d, pj] += data[k]
        ab[0, pj] -= shift


@numba.njit(cache=True)
def _row_reach(indptr, indices, position):
    """How far each row of the renumbered symmetric pattern reaches left of the diagonal:
    ``i - first[i]``, ``first[i]`` its first column with an entry."""
    n = indptr.shape[0] - 1
    reach = np.zeros(n, dtype=np.int64)
    for j in range(n):
        pj = position[j]
        for k in range(indptr[j], indptr[j + 1]):
            d = position[indices[k]] - pj
            if d > reach[pj + d]:
                reach[pj + d] = d
    return reach


@numba.njit(cache=True)
def _fill_lower_segment(indptr, indices, data, position, unknown, r0, r1, kd, shift, ab):
    """:func:`_fill_lower_band` of the diagonal block ``[r0, r1)`` (renumbered positions;
    ``unknown`` the inverse of ``position``) of ``A - shift I``: ``ab[i - j, j - r0] = A[i, j]``."""
    for c in range(r1 - r0):
        for i in range(kd + 1):
            ab[i, c] = 0.0
    for pj in range(r0, r1):
        j = unknown[pj]
        for k in range(indptr[j], indptr[j + 1]):
            pi = position[indices[k]]
            if pi >= pj and pi < r1:
                ab[pi - pj, pj - r0] += data[k]
        ab[0, pj - r0] -= shift


@numba.njit(cache=True)
def _coupling_block(indptr, indices, data, position, unknown, r, m, w, out):
    """``out[a, b] = A[r + a, r - w + b]`` (renumbered positions), the rows ``[r, r + m)`` of
    a segment that reach back into the ``w`` columns before it."""
    for a in range(m):
        for b in range(w):
            out[a, b] = 0.0
    for pj in range(r - w, r):
        j = unknown[pj]
        for k in range(indptr[j], indptr[j + 1]):
            pi = position[indices[k]]
            if pi >= r and pi < r + m:
                out[pi - r, pj - (r - w)] += data[k]


@numba.njit(cache=True)
def _trailing_factor(c, kd, w, out):
    """The trailing ``w x w`` block of the lower band factor ``c`` (``c[i - j, j] = L[i, j]``,
    bandwidth ``kd``), dense, in ``out``."""
    n = c.shape[1]
    o = n - w
    for a in range(w):
        for b in range(w):
            d = a - b
            out[a, b] = c[d, o + b] if 0 <= d <= kd else 0.0


@numba.njit(cache=True)
def _subtract_lower(ab, update):
    """``ab[i - j, j] -= update[i, j]`` for ``j <= i`` (a leading block's update, within the band)."""
    m = update.shape[0]
    for j in range(m):
        for i in range(j, m):
            ab[i - j, j] -= update[i, j]


def _segments(reach: np.ndarray, kd: int) -> tuple[list[tuple[int, int, int]], float]:
    """Consecutive segments ``(r0, r1, band)`` of the rows for the segmented Cholesky, and
    their cost (see :data:`SEGMENT_COST`): chunks of at least ``max(2 kd, 128)`` rows (each
    at least as long as any row reaches back, so a row reaches into the previous segment
    only), grouped into the runs of least total cost (dynamic programming over the
    chunks)."""
    n = len(reach)
    size = max(2 * kd, 128)
    bounds = list(range(0, n, size)) + [n]
    if len(bounds) > 2 and bounds[-1] - bounds[-2] < size:  # no short last chunk
        bounds.pop(-2)
    bounds = np.array(bounds, dtype=np.int64)
    bands = np.maximum.reduceat(reach, bounds[:-1])
    start, cost = _cheapest_runs(bounds, bands, float(ROW_COST), float(SEGMENT_COST))
    out = []
    c = len(bands)
    while c > 0:
        a = int(start[c])
        out.append((int(bounds[a]), int(bounds[c]), int(bands[a:c].max())))
        c = a
    out.reverse()
    return out, cost


@numba.njit(cache=True)
def _cheapest_runs(bounds, bands, row_cost, segment_cost):
    """Dynamic programme of :func:`_segments`: ``start[c]``, the first chunk of the last run
    in the cheapest grouping of the first ``c`` chunks, and the whole grouping's cost."""
    chunks = bands.shape[0]
    best = np.full(chunks + 1, np.inf)
    best[0] = 0.0
    start = np.zeros(chunks + 1, dtype=np.int64)
    for c in range(1, chunks + 1):
        band = 0
        for a in range(c - 1, -1, -1):  # the last run: chunks a .. c - 1
            band = max(band, bands[a])
            cost = best[a] + (bounds[c] - bounds[a]) * (row_cost + float(band) * float(band)) + segment_cost
            if cost < best[c]:
                best[c] = cost
                start[c] = a
    return start, best[chunks]


@numba.njit(cache=True)
def _det_sign(lu, kl, ku, piv):
    n = lu.shape[1]
    sign = 1
    for i in range(n):
        u = lu[kl + ku, i]
        if u < 0.0:
            sign = -sign
        elif u == 0.0:
            return 0
        if piv[i] != i:
            sign = -sign
    return sign


def _segmented_cholesky(indptr, indices, data, position, unknown, segments, reach, shift):
    """Cholesky factor of the renumbered ``A - shift I`` by segments of rows, each a banded
    Cholesky (``dpbtrf``) at its own bandwidth; ``None`` if a pivot is not positive.
    ``unknown`` is the inverse of ``position``.

    With ``L`` block lower triangular, segment ``s`` couples to the one before only
    through its first ``m`` rows, which reach back at most ``w`` columns: the factor's
    coupling block is ``X = A[R, C] T^{-T}`` (``R`` those rows, ``C`` the ``w`` columns, ``T``
    the previous segment's trailing ``w x w`` factor block: the columns before ``C`` stay
    zero in a forward substitution), and the segment factors ``A_ss - X X^T``, whose update
    lies in its leading ``m x m`` block, inside its band. Returns per segment
    ``(r0, r1, band, factor, m, w, X)``."""
    from scipy.linalg import lapack, solve_triangular

    pieces = []
    for s, (r0, r1, band) in enumerate(segments):
        ab = np.empty((band + 1, r1 - r0), order="F")
        _fill_lower_segment(indptr, indices, data, position, unknown, r0, r1, band, shift, ab)
        m = w = 0
        X = None
        if s:
            back = reach[r0:r1] - np.arange(r1 - r0)  # how far each row reaches before r0
            rows = np.flatnonzero(back > 0)
            if len(rows):
                m, w = int(rows[-1]) + 1, int(back.max())
                prev = pieces[-1]
                A = np.empty((m, w))
                _coupling_block(indptr, indices, data, position, unknown, r0, m, w, A)
                T = np.empty((w, w))
                _trailing_factor(prev[3], prev[2], w, T)
                X = solve_triangular(T, A.T, lower=True, check_finite=False).T
                _subtract_lower(ab, X @ X.T)
        c, info = lapack.dpbtrf(ab, lower=1, overwrite_ab=1)
        if info != 0:
            return None
        pieces.append((r0, r1, band, c, m, w, X))
    return pieces


def _segmented_solve(pieces, b: np.ndarray) -> np.ndarray:
    """``(L L^T)^{-1} b`` for the factor of :func:`_segmented_cholesky` (``b`` renumbered)."""
    from scipy.linalg import lapack

    vector = b.ndim == 1
    y = np.array(b.reshape(len(b), -1), dtype=float, order="F")

    def triangular(c, r0, r1, trans):
        y[r0:r1], info = lapack.dtbtrs(c, y[r0:r1], uplo="L", trans=trans)
        if info != 0:  # pragma: no cover - a positive definite factor has no zero pivot
            raise ValueError(f"dtbtrs: info {info}")

    for r0, r1, _, c, m, w, X in pieces:  # L y = b
        if m:
            y[r0:r0 + m] -= X @ y[r0 - w:r0]
        triangular(c, r0, r1, "N")
    for k in range(len(pieces) - 1, -1, -1):  # L^T x = y
        r0, r1, _, c, _, _, _ = pieces[k]
        if k + 1 < len(pieces):
            n0, _, _, _, m, w, X = pieces[k + 1]
            if m:
                y[n0 - w:n0] -= X.T @ y[n0:n0 + m]
        triangular(c, r0, r1, "T")
    return y[:, 0] if vector else y


class BandedLU:
    """Banded LU (or Cholesky) factors of a renumbered sparse matrix (see the module docstring).

    ``cholesky`` is true when the factors are Cholesky's (:meth:`factor` with
    ``symmetric=True`` on a positive definite matrix; its determinant is then positive).
    """

    __slots__ = ("lu", "piv", "kl", "ku", "order", "n", "cholesky", "segments")

    def __init__(self, lu, piv, kl, ku, order, cholesky=False, segments=None):
        self.lu, self.piv, self.kl, self.ku, self.order = lu, piv, kl, ku, order
        self.segments = segments  # the segmented Cholesky's pieces (see _segmented_cholesky), or None
        self.n = lu.shape[1] if lu is not None else segments[-1][1]
        self.cholesky = cholesky

    @classmethod
    def factor(cls, J, order: np.ndarray | None = None, shift: float = 0.0,
               limit: int | None = None, width: tuple[int, int] | None = None,
               symmetric: bool = False) -> "BandedLU | None":
        """Factor ``J - shift I`` (``J`` CSC, square); ``None`` if wider than ``limit``
        (default :data:`BAND_LIMIT`, read at the call: a negative value turns the banded
        path off, which the benchmarks use for the sparse-LU baseline). ``width``: the
        ``(kl, ku)`` of the renumbered pattern when the caller knows it (a problem whose
        pattern is fixed); otherwise it is measured.

        ``symmetric=True`` declares ``J`` symmetric (the caller's promise: only the
        entries on and below the diagonal are read for Cholesky): a banded Cholesky
        factorization (LAPACK ``dpbtrf``, a quarter of the LU's work) is tried first and
        kept if the matrix is positive definite, else the LU is computed; up to
        :data:`CHOLESKY_LIMIT` for the Cholesky attempt alone (``None`` if it fails).

        Raises ``RuntimeError`` if the matrix is exactly singular (a zero pivot of the
        LU), like scipy's sparse LU.
        """
        from scipy.linalg import lapack

        n = J.shape[0]
        limit = BAND_LIMIT if limit is None else limit
        if limit < 0:
            return None
        if order is None:
            position = unknown = np.arange(n, dtype=np.int64)
        else:
            order = unknown = np.asarray(order, dtype=np.int64)  # position -> unknown
            position = np.empty(n, dtype=np.int64)
            position[order] = np.arange(n, dtype=np.int64)
        indptr = np.asarray(J.indptr)
        indices = np.asarray(J.indices)
        kl, ku = _bandwidth(indptr, indices, position) if width is None else width
        if symmetric:  # a symmetric matrix's pattern can lose an entry on one side (a sum that came out 0)
            kl = ku = max(kl, ku)
        wide = kl > limit or ku > limit
        if wide and not (symmetric and kl <= CHOLESKY_LIMIT):
            return None
        data = np.asarray(J.data, dtype=float)
        tried = False
        if symmetric and kl >= SEGMENT_MIN_BAND:
            reach = _row_reach(indptr, indices, position)
            segments, cost = _segments(reach, kl)
            if len(segments) > 1 and n * (ROW_COST + kl ** 2) >= SEGMENT_GAIN * cost:
                tried = True
                pieces = _segmented_cholesky(indptr, indices, data, position, unknown, segments, reach, float(shift))
                if pieces is not None:
                    return cls(None, None, kl, ku, order, cholesky=True, segments=pieces)
        if symmetric and not tried:
            ab = np.empty((kl + 1, n), order="F")
            _fill_lower_band(indptr, indices, data, position, kl, float(shift), ab)
            c, info = lapack.dpbtrf(ab, lower=1, overwrite_ab=1)
            if info == 0:
                return cls(c, None, kl, ku, order, cholesky=True)
        if symmetric and wide:  # not positive definite: a sparse LU beats a wide banded one
            return None
        ab = np.empty((2 * kl + ku + 1, n), order="F")
        _fill_band(indptr, indices, data, position, kl, ku, float(shift), ab)
        lu, piv, info = lapack.dgbtrf(ab, kl, ku, overwrite_ab=1)
        if info < 0:  # pragma: no cover - a wrong argument, not a property of the matrix
            raise ValueError(f"dgbtrf: illegal argument {-info}")
        if info > 0:
            raise RuntimeError("Factor is exactly singular")
        return cls(lu, piv, kl, ku, order)

    def solve(self, b: np.ndarray) -> np.ndarray:
        """``(J - shift I)^{-1} b`` for ``b`` of shape ``(n,)`` or ``(n, k)``."""
        from scipy.linalg import lapack

        b = np.asarray(b, dtype=float)
        rhs = b if self.order is None else b[self.order]
        if self.segments is not None:
            x, info = _segmented_solve(self.segments, rhs), 0  # it checks its own calls
        elif self.cholesky:
            x, info = lapack.dpbtrs(self.lu, rhs, lower=1)
        else:
            x, info = lapack.dgbtrs(self.lu, self.kl, self.ku, rhs, self.piv)
        if info != 0:  # pragma: no cover
            raise ValueError(f"banded solve: illegal argument {-info}")
        if self.order is None:
            return x
        out = np.empty_like(x)
        out[self.order] = x
        return out

    @property
    def det_sign(self) -> int:
        """Sign of ``det(J - shift I)`` (+1 for Cholesky factors; 0 never occurs: a zero
        pivot raises in :meth:`factor`)."""
        if self.cholesky:
            return 1
        return int(_det_sign(self.lu, self.kl, self.ku, self.piv))


def load_kernels() -> None:
    """Run every compiled kernel of this module once on a small matrix (the Cholesky path of a
    positive definite one, the LU path and its determinant sign of an indefinite one, the
    segmented Cholesky on two segments), so that numba loads or compiles them before a
    caller's clock starts."""
    import scipy.sparse

    for diagonal in (4.0, -4.0):  # -4: indefinite once shifted below, so the LU path runs
        J = scipy.sparse.diags([np.ones(3), np.full(4, diagonal), np.ones(3)], [-1, 0, 1], format="csc")
        for symmetric in (True, False):
            lu = BandedLU.factor(J, shift=-1.0 if diagonal > 0 else 1.0, limit=4, symmetric=symmetric)
            lu.solve(np.ones(4))
            lu.det_sign  # noqa: B018
    J = scipy.sparse.diags([np.ones(7), np.full(8, 4.0), np.ones(7)], [-1, 0, 1], format="csc")
    position = np.arange(8, dtype=np.int64)
    reach = _row_reach(np.asarray(J.indptr), np.asarray(J.indices), position)
    _segments(reach, 1)
    pieces = _segmented_cholesky(np.asarray(J.indptr), np.asarray(J.indices), np.asarray(J.data, dtype=float),
                                 position, position, [(0, 4, 1), (4, 8, 1)], reach, 0.0)
    _segmented_solve(pieces, np.ones(8))
    path = scipy.sparse.diags([np.ones(3), np.ones(3)], [-1, 1], format="csr")  # as the contact model's graphs
    narrowest_order(path.indptr, path.indices, np.zeros(1, dtype=np.int64), (path.indptr, path.indices))
