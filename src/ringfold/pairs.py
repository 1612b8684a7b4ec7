"""Close pairs of points: every pair closer than a distance, from a cell list in compiled code.

Contract: :func:`close_pairs` returns the index pairs ``i < j`` of an ``(n, 3)`` point set
with ``|p_i - p_j| <= bound``, sorted by ``(i, j)``. It stands in for a KD-tree's
``query_pairs`` in the shape analysis (the self-contact and passage searches), without
importing ``scipy.spatial`` (0.1-0.2 s of every command's start-up) and without building
a tree per call.

The points are binned into cubic cells of side at least ``bound`` (a counting sort of
their cell numbers), so a pair within ``bound`` lies in the same or in adjacent cells;
each point is compared with the points of the 27 cells around its own. The cell side is
doubled until there are at most about eight cells per point, so sparse point sets in a
large box use little memory. The cost is linear in ``n`` for curves whose points are not
all bunched together (quadratic at worst).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["close_pairs", "load_pair_search"]


def close_pairs(points: np.ndarray, bound: float) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs ``(i, j)``, ``i < j``, of the points within ``bound`` of each other.

    Parameters
    ----------
    points : array_like, shape (n, 3)
        Finite coordinates (any length unit).
    bound : float
        Largest distance (same unit), finite and ``>= 0``; pairs at exactly ``bound`` count.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        ``i`` and ``j`` (``int64``), sorted by ``i`` then ``j``.
    """
    pts = np.ascontiguousarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must have shape (n, 3), got {pts.shape}")
    bound = float(bound)
    if not (math.isfinite(bound) and bound >= 0.0):
        raise ValueError(f"bound must be finite and >= 0, got {bound!r}")
    if not np.all(np.isfinite(pts)):
        raise ValueError("points must be finite")
    if len(pts) < 2:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    return _close_pairs(pts, bound)


def load_pair_search() -> None:
    """Run the compiled search once on a few points, so that numba loads it (on a first run:
    compiles it into the on-disk cache) now rather than in the caller's first search."""
    close_pairs(np.eye(3), 1.0)


@njit(cache=True)
def _close_pairs(points, bound):
    n = points.shape[0]
    lo = np.empty(3)
    extent = 0.0
    for a in range(3):
        lo[a] = points[0, a]
        hi = points[0, a]
        for i in range(1, n):
            v = points[i, a]
            if v < lo[a]:
                lo[a] = v
            if v > hi:
                hi = v
        if hi - lo[a] > extent:
            extent = hi - lo[a]
    side = bound
    if not side > 0.0:
        side = extent / n if extent > 0.0 else 1.0
    dims = np.empty(3, dtype=np.int64)
    while True:
        cells = 1.0
        for a in range(3):
            cells *= math.floor(extent / side) + 1.0
        if cells <= 8.0 * n + 64.0:
            break
        side *= 2.0
    for a in range(3):
        dims[a] = int(math.floor(extent / side)) + 1
    ncell = dims[0] * dims[1] * dims[2]
    # counting sort of the points by cell
    coords = np.empty((n, 3), dtype=np.int64)
    start = np.zeros(ncell + 1, dtype=np.int64)
    for i in range(n):
        for a in range(3):
            c = int(math.floor((points[i, a] - lo[a]) / side))
            if c >= dims[a]:
                c = dims[a] - 1
            coords[i, a] = c
        start[(coords[i, 0] * dims[1] + coords[i, 1]) * dims[2] + coords[i, 2] + 1] += 1
    for c in range(ncell):
        start[c + 1] += start[c]
    fill = np.empty(ncell, dtype=np.int64)
    for c in range(ncell):
        fill[c] = start[c]
    members = np.empty(n, dtype=np.int64)
    for i in range(n):
        c = (coords[i, 0] * dims[1] + coords[i, 1]) * dims[2] + coords[i, 2]
        members[fill[c]] = i
        fill[c] += 1
    bound2 = bound * bound
    capacity = 8 * n
    out_i = np.empty(capacity, dtype=np.int64)
    out_j = np.empty(capacity, dtype=np.int64)
    count = 0
    near = np.empty(n, dtype=np.int64)
    for i in range(n):
        found = 0
        for dx in range(-1, 2):
            cx = coords[i, 0] + dx
            if cx < 0 or cx >= dims[0]:
                continue
            for dy in range(-1, 2):
                cy = coords[i, 1] + dy
                if cy < 0 or cy >= dims[1]:
                    continue
                for dz in range(-1, 2):
                    cz = coords[i, 2] + dz
                    if cz < 0 or cz >= dims[2]:
                        continue
                    c = (cx * dims[1] + cy) * dims[2] + cz
                    for k in range(start[c], start[c + 1]):
                        j = members[k]
                        if j <= i:
                            continue
                        d2 = 0.0
                        for a in range(3):
                            d = points[i, a] - points[j, a]
                            d2 += d * d
                        if d2 <= bound2:
                            near[found] = j
                            found += 1
        # j in increasing order (insertion sort: a point has few neighbours)
        for p in range(1, found):
            v = near[p]
            q = p - 1
            while q >= 0 and near[q] > v:
                near[q + 1] = near[q]
                q -= 1
            near[q + 1] = v
        if count + found > capacity:
            while count + found > capacity:
                capacity *= 2
            grown_i = np.empty(capacity, dtype=np.int64)
            grown_j = np.empty(capacity, dtype=np.int64)
            for p in range(count):
                grown_i[p] = out_i[p]
                grown_j[p] = out_j[p]
            out_i, out_j = grown_i, grown_j
        for p in range(found):
            out_i[count] = i
            out_j[count] = near[p]
            count += 1
    ri = np.empty(count, dtype=np.int64)
    rj = np.empty(count, dtype=np.int64)
    for p in range(count):
        ri[p] = out_i[p]
        rj[p] = out_j[p]
    return ri, rj
