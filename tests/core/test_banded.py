"""The banded LU of renumbered sparse matrices (ringfold.banded) against dense linear algebra."""

import numpy as np
import pytest
import scipy.sparse

import ringfold.banded as banded
from ringfold.banded import BandedLU, bandwidth, folded_order
from ringfold.continuation import _SparseLU, det_sign


def _ring_matrix(blocks, block, rng, symmetric=True, wrap=True, shift=0.0):
    """A random block-tridiagonal matrix with (optionally) the closing wrap-around blocks,
    indefinite, of ``blocks`` blocks of ``block`` unknowns."""
    n = blocks * block
    A = np.zeros((n, n))
    for j in range(blocks):
        k = (j + 1) % blocks
        if k == 0 and not wrap:
            continue
        for a, b in ((j, j), (j, k), (k, k)):
            A[a * block:(a + 1) * block, b * block:(b + 1) * block] += rng.standard_normal((block, block))
    if symmetric:
        A = A + A.T
    A += shift * np.eye(n)
    return A


@pytest.mark.parametrize("blocks, block", [(5, 1), (12, 3), (40, 7), (41, 7)])
@pytest.mark.parametrize("symmetric", [True, False])
def test_folded_banded_solve_matches_dense(blocks, block, symmetric):
    rng = np.random.default_rng(blocks * block + symmetric)
    A = _ring_matrix(blocks, block, rng, symmetric)
    J = scipy.sparse.csc_matrix(A)
    order = folded_order(blocks, block)
    assert sorted(order) == list(range(blocks * block))
    position = np.empty_like(order)
    position[order] = np.arange(len(order))
    kl, ku = bandwidth(J.indptr, J.indices, position)
    assert max(kl, ku) <= 3 * block - 1  # neighbours at most two blocks apart
    lu = BandedLU.factor(J, order)
    b = rng.standard_normal((blocks * block, 2))
    x = lu.solve(b)
    # backward error at round-off (the random matrices are indefinite, of any condition)
    assert np.linalg.norm(A @ x - b) <= 1e-13 * np.linalg.norm(A, 2) * np.linalg.norm(x)
    x_dense = np.linalg.solve(A, b)
    assert np.linalg.norm(x - x_dense) <= 1e-13 * np.linalg.cond(A) * np.linalg.norm(x_dense)
    np.testing.assert_allclose(lu.solve(b[:, 0]), x[:, 0], rtol=1e-14, atol=0)
    assert lu.det_sign == int(np.sign(np.linalg.slogdet(A)[0]))


def test_solve_is_accurate_to_1e_12_relative():
    """A well-conditioned ring matrix (diagonally dominant): the banded solution agrees
    with the dense one to 1e-12 relative, in the natural and the folded numbering."""
    rng = np.random.default_rng(3)
    A = _ring_matrix(60, 7, rng, shift=80.0)
    J = scipy.sparse.csc_matrix(A)
    b = rng.standard_normal(A.shape[0])
    x_dense = np.linalg.solve(A, b)
    lu = BandedLU.factor(J, folded_order(60, 7))
    assert np.linalg.norm(lu.solve(b) - x_dense) <= 1e-12 * np.linalg.norm(x_dense)
    # natural numbering: the wrap-around makes the band as wide as the matrix
    assert BandedLU.factor(J) is None
    A_open = _ring_matrix(60, 7, rng, wrap=False, shift=80.0)
    lu = BandedLU.factor(scipy.sparse.csc_matrix(A_open))
    assert (lu.kl, lu.ku) == (13, 13)
    x_open = np.linalg.solve(A_open, b)
    assert np.linalg.norm(lu.solve(b) - x_open) <= 1e-12 * np.linalg.norm(x_open)


def test_shift_and_determinant_sign_of_an_indefinite_matrix():
    rng = np.random.default_rng(5)
    A = _ring_matrix(30, 4, rng)
    J = scipy.sparse.csc_matrix(A)
    eig = np.linalg.eigvalsh(A)
    for shift in (eig[3] - 1e-3, eig[3] + 1e-3, 0.0, -50.0):
        lu = BandedLU.factor(J, folded_order(30, 4), shift)
        B = A - shift * np.eye(len(A))
        assert lu.det_sign == int(np.sign(np.linalg.slogdet(B)[0]))
        b = rng.standard_normal(len(A))
        np.testing.assert_allclose(B @ lu.solve(b), b, rtol=0, atol=1e-9 * np.abs(b).max() * np.linalg.cond(B))


def test_exactly_singular_raises_like_superlu():
    A = np.diag([1.0, 2.0, 0.0, 3.0])
    with pytest.raises(RuntimeError):
        BandedLU.factor(scipy.sparse.csc_matrix(A))
    assert det_sign(scipy.sparse.csc_matrix(A)) == 0


def test_engine_lu_uses_the_band_order_and_falls_back_when_wide(monkeypatch):
    rng = np.random.default_rng(11)
    A = _ring_matrix(50, 7, rng)
    J = scipy.sparse.csc_matrix(A)
    b = rng.standard_normal(len(A))
    plain = _SparseLU(J)  # natural numbering with the wrap-around: too wide, SuperLU
    assert plain.banded is None
    J.band_order = folded_order(50, 7)
    fast = _SparseLU(J)
    assert fast.banded is not None
    assert fast.det_sign == plain.det_sign == int(np.sign(np.linalg.slogdet(A)[0]))
    x = np.linalg.solve(A, b)
    scale = np.linalg.cond(A) * np.abs(x).max()
    assert np.max(np.abs(fast.solve(b) - x)) <= 1e-13 * scale
    assert np.max(np.abs(plain.solve(b) - x)) <= 1e-13 * scale
    monkeypatch.setattr(banded, "BAND_LIMIT", -1)  # the switch the benchmark's baseline uses
    assert _SparseLU(J).banded is None


def test_symmetric_positive_definite_matrices_use_cholesky_and_others_the_lu():
    rng = np.random.default_rng(8)
    A = _ring_matrix(40, 7, rng)
    eig = np.linalg.eigvalsh(A)
    J = scipy.sparse.csc_matrix(A)
    b = rng.standard_normal(len(A))
    order = folded_order(40, 7)
    for shift, definite in ((eig[0] - 1e-2, True), (eig[0] + 1e-2, False), (eig[5] - 1e-2, False)):
        lu = BandedLU.factor(J, order, shift, symmetric=True)
        assert lu.cholesky is definite
        B = A - shift * np.eye(len(A))
        assert lu.det_sign == int(np.sign(np.linalg.slogdet(B)[0]))
        x = np.linalg.solve(B, b)
        assert np.linalg.norm(lu.solve(b) - x) <= 1e-12 * np.linalg.cond(B) * np.linalg.norm(x)
    # diagonally dominant: well conditioned, Cholesky to 1e-12 relative
    A_dd = _ring_matrix(40, 7, rng, shift=80.0)
    lu = BandedLU.factor(scipy.sparse.csc_matrix(A_dd), order, symmetric=True)
    assert lu.cholesky and lu.det_sign == 1
    x = np.linalg.solve(A_dd, b)
    assert np.linalg.norm(lu.solve(b) - x) <= 1e-12 * np.linalg.norm(x)
    np.testing.assert_allclose(lu.solve(np.column_stack([b, 2 * b])), np.column_stack([x, 2 * x]), rtol=1e-12)


def test_wide_symmetric_bands_get_cholesky_or_nothing():
    """Beyond BAND_LIMIT a declared-symmetric matrix is factored by Cholesky if it is
    positive definite, else left to the sparse LU (None), never to a wide banded LU."""
    rng = np.random.default_rng(2)
    n = 400
    A = np.zeros((n, n))
    for d in range(0, 61):
        v = rng.standard_normal(n - d)
        A += np.diag(v, -d) + (np.diag(v, d) if d else 0)
    eig = np.linalg.eigvalsh(A)
    J = scipy.sparse.csc_matrix(A)
    assert BandedLU.factor(J) is None  # 60 > BAND_LIMIT
    lu = BandedLU.factor(J, shift=eig[0] - 1.0, symmetric=True)
    assert lu.cholesky and lu.det_sign == 1
    B = A - (eig[0] - 1.0) * np.eye(n)
    b = rng.standard_normal(n)
    x = np.linalg.solve(B, b)
    assert np.linalg.norm(lu.solve(b) - x) <= 1e-12 * np.linalg.cond(B) * np.linalg.norm(x)
    assert BandedLU.factor(J, shift=eig[2] + 1e-3, symmetric=True) is None


def _ring_graph(N, chords=()):
    """The graph of a ring of N nodes plus chords, symmetric CSR, and its edges (rows, cols)."""
    j = np.arange(N)
    rows = np.concatenate([j, [a for a, _ in chords]]).astype(np.int64)
    cols = np.concatenate([(j + 1) % N, [b for _, b in chords]]).astype(np.int64)
    g = scipy.sparse.coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(N, N)).tocsr()
    g = (g + g.T).tocsr()
    return g, (g.indptr, g.indices), rows, cols


def _band(order, rows, cols):
    pos = np.empty(len(order), dtype=np.int64)
    pos[order] = np.arange(len(order))
    return int(np.abs(pos[rows] - pos[cols]).max())


def test_cuthill_mckee_from_the_best_start_numbers_a_ring_and_a_touching_ring_narrowly():
    """A cycle numbered breadth first from any node has band 2 (its minimum). A ring
    touching itself at two places, (0, 48) and (24, 72) of 96 nodes, is four strands
    between two junctions: from a junction every level holds one node of each strand
    (band 4); from the middle of a strand, six strands meet two levels apart (band 6);
    scipy's pseudo-peripheral start gives 5. The returned order is a permutation whose
    band is the one reported."""
    from scipy.sparse.csgraph import reverse_cuthill_mckee

    from ringfold.banded import narrowest_order

    g, pattern, rows, cols = _ring_graph(96)
    order, band = narrowest_order(g.indptr, g.indices, np.array([5]), pattern)
    assert band == 2 and _band(order, rows, cols) == 2
    g, pattern, rows, cols = _ring_graph(96, [(0, 48), (24, 72)])
    assert narrowest_order(g.indptr, g.indices, np.array([12]), pattern)[1] == 6
    assert narrowest_order(g.indptr, g.indices, np.array([0]), pattern)[1] == 4
    order, band = narrowest_order(g.indptr, g.indices, np.arange(0, 96, 12), pattern)
    assert band == 4 and np.array_equal(np.sort(order), np.arange(96)) and _band(order, rows, cols) == 4
    assert _band(reverse_cuthill_mckee(g, symmetric_mode=True), rows, cols) == 5


def _variable_band(n, bands, rng, shift=0.0):
    """A random symmetric matrix whose row ``i`` reaches ``bands(i)`` columns left of the
    diagonal (its last entry there nonzero), ``shift`` on the diagonal; dense."""
    A = np.zeros((n, n))
    for i in range(n):
        k = min(bands(i), i)
        A[i, i - k:i] = rng.standard_normal(k)
        A[i, i - k] = 1.0 + rng.random()  # the reach itself, never a zero that shortens it
    A = A + A.T + shift * np.eye(n)
    return A


def test_a_band_wide_only_in_places_is_factored_in_segments_as_accurately(monkeypatch):
    """A positive definite matrix of band 30 with stretches of band 90 (in the middle and at
    the end, as a pinched ring's Hessian): the Cholesky runs in segments, each at its own
    band, and solves (one and several right-hand sides, renumbered, shifted) agree with
    dense LAPACK to round-off times the condition number; its determinant sign is +1."""
    rng = np.random.default_rng(5)
    n = 3000
    A = _variable_band(n, lambda i: 90 if (1400 <= i < 1500 or i >= 2900) else 30, rng)
    shift = np.linalg.eigvalsh(A)[0] - 5.0
    order = rng.permutation(n)
    inverse = np.empty(n, dtype=np.int64)
    inverse[order] = np.arange(n)
    P = A[np.ix_(inverse, inverse)]  # P renumbered by order is A
    J = scipy.sparse.csc_matrix(P)
    lu = BandedLU.factor(J, order, shift, symmetric=True)
    assert lu.cholesky and lu.det_sign == 1 and lu.kl == 90
    assert lu.segments is not None and len(lu.segments) >= 3
    assert max(band for _, _, band, *_ in lu.segments) == 90
    assert min(band for _, _, band, *_ in lu.segments) == 30
    B = P - shift * np.eye(n)
    b = rng.standard_normal((n, 3))
    x = np.linalg.solve(B, b)
    bound = 1e-13 * np.linalg.cond(B) * np.linalg.norm(x)
    assert np.linalg.norm(lu.solve(b) - x) <= bound
    assert np.linalg.norm(lu.solve(b[:, 0]) - x[:, 0]) <= bound
    monkeypatch.setattr(banded, "SEGMENT_MIN_BAND", 10 ** 9)  # for comparison: one band
    whole = BandedLU.factor(J, order, shift, symmetric=True)
    assert whole.segments is None
    assert np.linalg.norm(lu.solve(b) - whole.solve(b)) <= bound


def test_an_indefinite_matrix_with_a_varying_band_falls_back_to_the_lu(monkeypatch):
    """The segmented Cholesky meets a non-positive pivot: the banded LU takes over where
    the band allows one (else the sparse LU's ``None``), with the determinant sign and the
    solution of dense LAPACK."""
    rng = np.random.default_rng(6)
    n = 3000
    A = _variable_band(n, lambda i: 70 if i >= 2900 else 30, rng)
    shift = float(np.linalg.eigvalsh(A)[3]) + 1e-3  # four negative eigenvalues
    J = scipy.sparse.csc_matrix(A)
    attempts = []
    segmented = banded._segmented_cholesky

    def spy(*args):
        attempts.append(segmented(*args))
        return attempts[-1]

    monkeypatch.setattr(banded, "_segmented_cholesky", spy)
    assert BandedLU.factor(J, shift=shift, symmetric=True) is None  # 70 > BAND_LIMIT: the sparse LU's
    lu = BandedLU.factor(J, shift=shift, symmetric=True, limit=80)
    assert attempts == [None, None]  # tried, and refused, both times
    assert not lu.cholesky and lu.segments is None
    B = A - shift * np.eye(n)
    assert lu.det_sign == int(np.sign(np.linalg.slogdet(B)[0])) == 1
    b = rng.standard_normal(n)
    x = np.linalg.solve(B, b)
    assert np.linalg.norm(lu.solve(b) - x) <= 1e-13 * np.linalg.cond(B) * np.linalg.norm(x)


def test_segments_are_the_cheapest_grouping_of_the_chunks():
    """The dynamic programme against every grouping of 8 chunks into consecutive runs."""
    import itertools

    rng = np.random.default_rng(4)
    kd = 80
    size = 2 * kd
    chunk_bands = rng.choice([20, 34, 52, 80], 8)
    reach = np.repeat(chunk_bands, size)
    segments, cost = banded._segments(reach, kd)
    bounds = np.arange(9) * size
    best = np.inf
    for cuts in itertools.product([0, 1], repeat=7):
        edges = [0] + [k + 1 for k in range(7) if cuts[k]] + [8]
        c = sum((bounds[b] - bounds[a]) * (banded.ROW_COST + int(chunk_bands[a:b].max()) ** 2) + banded.SEGMENT_COST
                for a, b in zip(edges[:-1], edges[1:]))
        best = min(best, c)
    assert cost == best
    assert [s[0] for s in segments] == sorted(s[0] for s in segments) and segments[-1][1] == len(reach)
    assert all(band == reach[r0:r1].max() for r0, r1, band in segments)
