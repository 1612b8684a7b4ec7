"""The compiled pair search (ringfold.pairs.close_pairs) against an all-pairs scan."""

from __future__ import annotations

import numpy as np
import pytest

from ringfold.pairs import close_pairs


def _all_pairs(points: np.ndarray, bound: float) -> tuple[np.ndarray, np.ndarray]:
    i, j = np.triu_indices(len(points), k=1)
    d2 = ((points[i] - points[j]) ** 2).sum(axis=1)
    keep = d2 <= bound * bound
    return i[keep], j[keep]


def _point_sets():
    rng = np.random.default_rng(11)
    for trial in range(60):
        n = int(rng.integers(2, 400))
        scale = 10.0 ** rng.uniform(-4, 4)
        pts = rng.standard_normal((n, 3)) * scale
        if trial % 4 == 0:
            pts[:, 2] = 0.0  # flat, as a planar folded ring
        if trial % 5 == 0:
            pts[n // 2:] = pts[: n - n // 2]  # coincident points (stacked loops)
        bound = scale * 10.0 ** rng.uniform(-3, 0.7)
        yield pts, bound
    # a thin line of points far apart compared with the bound (many empty cells)
    yield np.stack([np.linspace(0, 1e6, 50), np.zeros(50), np.zeros(50)], axis=1), 1.0
    # all points within the bound of each other, and a zero bound with repeated points
    pts = np.random.default_rng(3).random((40, 3))
    yield pts, 10.0
    yield np.repeat(pts[:5], 3, axis=0), 0.0


_SETS = list(_point_sets())


@pytest.mark.parametrize("case", range(len(_SETS)))
def test_close_pairs_are_exactly_the_all_pairs_scan_in_order(case):
    points, bound = _SETS[case]
    i, j = close_pairs(points, bound)
    ri, rj = _all_pairs(points, bound)
    assert i.dtype == np.int64 and j.dtype == np.int64
    assert np.all(i < j)
    assert np.array_equal(i, ri) and np.array_equal(j, rj)


def test_pairs_at_exactly_the_bound_count():
    points = np.array([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [1.5, 0.0, 0.0]])
    assert [list(a) for a in close_pairs(points, 1.0)] == [[0, 1], [1, 2]]
    assert [list(a) for a in close_pairs(points, np.nextafter(1.0, 0.0))] == [[0], [1]]


def test_fewer_than_two_points_have_no_pairs():
    for n in (0, 1):
        i, j = close_pairs(np.zeros((n, 3)), 1.0)
        assert len(i) == len(j) == 0


@pytest.mark.parametrize("points, bound, message", [
    (np.zeros((4, 2)), 1.0, "shape"),
    (np.array([[0.0, 0.0, np.nan], [1.0, 0.0, 0.0]]), 1.0, "finite"),
    (np.zeros((4, 3)), -1.0, ">= 0"),
    (np.zeros((4, 3)), np.inf, "finite"),
])
def test_bad_input_says_what_is_allowed(points, bound, message):
    with pytest.raises(ValueError, match=message):
        close_pairs(points, bound)
