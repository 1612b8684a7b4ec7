"""Geometric analysis of (folded) ring centrelines.

A ring centreline is a closed polyline given as an array ``points`` of shape
``(n, 3)`` (or ``(n, 2)`` for the planar functions).  The curve is closed
*implicitly*: the last point is **not** a repeat of the first, and the segment
``points[-1] -> points[0]`` closes it.  Segment ``k`` joins ``points[k]`` to
``points[(k + 1) % n]``.  Any consistent length unit may be used; lengths are
returned in that unit, areas in that unit squared, angles in radians.

Contents
--------
* :func:`best_fit_plane`, :func:`planarity`, :func:`project_to_plane` --
  least-squares plane of a (nearly) planar folded ring and in-plane
  coordinates.
* :func:`turning_number`, :func:`loop_count`, :func:`winding_number` --
  topological counts of a planar closed polygon.
* :func:`filled_area`, :func:`packing_ratio` -- area of the region covered
  by the folded ring, counting overlapping coverings once (a circle folded
  into a three-times-covered circle of one third the radius fills
  ``pi r**2 / 9`` of the original disc, not three times that).
* :func:`find_self_contacts`, :func:`self_intersects` -- detection of places
  where the strip (of cross-section size ``section_size``) passes through
  itself in 3D, as opposed to layers stacked side by side.
* :func:`find_passages` -- the moments where a *moving* centreline passes
  through itself: two strands that swap sides between two frames of a path.

Contract
--------
* Inputs are converted with :func:`numpy.asarray` to ``float64`` and must be
  finite; wrong shapes raise :class:`ValueError`.  Inputs are never modified.
* The functions are pure (no printing, no plotting, no global state) and
  depend only on numpy, shapely and a compiled pair search
  (:mod:`ringfold.pairs`).
* Loops of a folded ring may lie exactly on top of each other (coincident up
  to ~1e-9 relative noise); :func:`filled_area` snaps coordinates to a grid so
  that such coverings become exactly coincident before the planar arrangement
  is built.

What this module does not do
----------------------------
* It does not resample, smooth or reorder curves: the polyline *is* the
  geometry (areas are those of the polygon, not of the smooth curve it
  samples).
* It does not model the strip's width or twist: self-contact detection only
  looks at centreline distances and directions.
* It does not check that the 3D curve is planar before projecting; use
  :func:`planarity` for that.
* Winding numbers of points lying exactly on the curve are not specified.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

# shapely (filled_area) and the compiled pair search are imported where they are used, so
# that importing this module (and the command line's start-up) does not pay for them

__all__ = [
    "Contact",
    "Passage",
    "best_fit_plane",
    "filled_area",
    "find_passages",
    "find_self_contacts",
    "loop_count",
    "packing_ratio",
    "planarity",
    "project_to_plane",
    "self_intersects",
    "turning_number",
    "winding_number",
]

#: Default relative tolerance (times the bounding-box diagonal) below which
#: consecutive points are treated as repeated and dropped.
_REPEAT_RTOL = 1e-12

#: Default snapping grid of :func:`filled_area`, relative to the bounding-box
#: diagonal of the curve.
_GRID_RTOL = 1e-7

#: Target number of segment pairs examined at once by
#: :func:`find_self_contacts` (bounds the memory use).
_PAIR_BLOCK = 1_000_000


# ---------------------------------------------------------------------------
# input helpers
# ---------------------------------------------------------------------------


def _as_points(points: np.ndarray, dim: int | None, name: str = "points") -> np.ndarray:
    """Validate a point array and return it as a float64 array.

    Parameters
    ----------
    points : array_like, shape (n, dim)
        Point coordinates.
    dim : int or None
        Required number of columns; ``None`` accepts 2 or 3.
    name : str
        Argument name used in error messages.

    Returns
    -------
    numpy.ndarray, shape (n, dim)
        The points as a float64 array (a copy if a conversion was needed).
    """
    arr = np.asarray(points, dtype=np.float64)
    if arr.ndim != 2 or (dim is not None and arr.shape[1] != dim) or (
        dim is None and arr.shape[1] not in (2, 3)
    ):
        want = f"(n, {dim})" if dim is not None else "(n, 2) or (n, 3)"
        raise ValueError(f"{name} must have shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    return arr


def _bbox_diagonal(points: np.ndarray) -> float:
    """Length of the diagonal of the axis-aligned bounding box of ``points``."""
    if len(points) == 0:
        return 0.0
    return float(np.linalg.norm(np.ptp(points, axis=0)))


def _drop_repeated(points: np.ndarray, rtol: float = _REPEAT_RTOL) -> np.ndarray:
    """Drop consecutive (cyclically) repeated points of a closed polyline.

    A point is dropped when it lies within ``rtol`` times the bounding-box
    diagonal of the previously kept point (the closing segment
    ``points[-1] -> points[0]`` included).

    Parameters
    ----------
    points : numpy.ndarray, shape (n, d)
        Closed polyline (last point not repeated).
    rtol : float
        Relative tolerance (dimensionless).

    Returns
    -------
    numpy.ndarray, shape (m, d)
        The polyline without zero-length segments, ``m <= n``.
    """
    n = len(points)
    if n < 2:
        return points
    tol = rtol * _bbox_diagonal(points)
    seg = np.linalg.norm(np.roll(points, -1, axis=0) - points, axis=1)
    if np.all(seg > tol):
        return points
    keep = [0]
    for k in range(1, n):
        if np.linalg.norm(points[k] - points[keep[-1]]) > tol:
            keep.append(k)
    while len(keep) > 1 and np.linalg.norm(points[keep[-1]] - points[keep[0]]) <= tol:
        keep.pop()
    return points[keep]


# ---------------------------------------------------------------------------
# plane fitting and projection
# ---------------------------------------------------------------------------


def best_fit_plane(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Least-squares plane through a set of 3D points.

    The plane passes through the centroid and its normal is the right
    singular vector of the centred points with the smallest singular value.
    The normal is oriented so that the closed polyline ``points`` circulates
    counterclockwise about it (non-negative vector area along the normal);
    this makes projections with :func:`project_to_plane` reproducible.  For a
    curve with zero vector area (e.g. a figure-eight) the sign is arbitrary.

    Parameters
    ----------
    points : array_like, shape (n, 3)
        Point coordinates, any length unit; ``n >= 1``.

    Returns
    -------
    origin : numpy.ndarray, shape (3,)
        Centroid of the points (same unit as ``points``).
    normal : numpy.ndarray, shape (3,)
        Unit normal of the plane (dimensionless).
    basis : numpy.ndarray, shape (2, 3)
        Rows are two orthonormal in-plane axes, ``basis[0]`` along the
        direction of largest spread, right-handed with the normal:
        ``cross(basis[0], basis[1]) == normal``.
    """
    pts = _as_points(points, 3)
    if len(pts) == 0:
        raise ValueError("points must contain at least one point")
    origin = pts.mean(axis=0)
    centred = pts - origin
    # the reduced decomposition (never an n x n factor) has a 3 x 3 vt once n >= 3
    _, _, vt = np.linalg.svd(centred, full_matrices=len(pts) < 3)
    e0 = vt[0]
    normal = vt[2]
    # Orient the normal along the vector area of the closed polyline.
    vec_area = 0.5 * np.cross(centred, np.roll(centred, -1, axis=0)).sum(axis=0)
    if float(vec_area @ normal) < 0.0:
        normal = -normal
    e1 = np.cross(normal, e0)
    e1 /= np.linalg.norm(e1)
    # Re-derive the normal so that the triad is exactly right-handed.
    normal = np.cross(e0, e1)
    return origin, normal, np.vstack([e0, e1])


def planarity(points: np.ndarray) -> float:
    """Relative deviation of a point set from its best-fit plane.

    Parameters
    ----------
    points : array_like, shape (n, 3)
        Point coordinates, any length unit.

    Returns
    -------
    float
        RMS distance of the points from the plane of :func:`best_fit_plane`
        divided by their RMS distance from the centroid (dimensionless,
        in ``[0, 1/sqrt(3)]``).  ``0.0`` for a planar curve and for a set of
        coincident points.
    """
    pts = _as_points(points, 3)
    if len(pts) == 0:
        raise ValueError("points must contain at least one point")
    centred = pts - pts.mean(axis=0)
    total = float(np.sqrt(np.mean(np.sum(centred**2, axis=1))))
    if total == 0.0:
        return 0.0
    _, normal, _ = best_fit_plane(pts)
    off = float(np.sqrt(np.mean((centred @ normal) ** 2)))
    return off / total


def _basis_from_normal(normal: np.ndarray) -> np.ndarray:
    """Two orthonormal axes spanning the plane orthogonal to ``normal``.

    Returns ``basis`` of shape (2, 3) with ``cross(basis[0], basis[1])``
    equal to the unit normal.
    """
    axis = np.zeros(3)
    axis[int(np.argmin(np.abs(normal)))] = 1.0
    e0 = axis - (axis @ normal) * normal
    e0 /= np.linalg.norm(e0)
    e1 = np.cross(normal, e0)
    return np.vstack([e0, e1])


def project_to_plane(
    points: np.ndarray,
    origin: np.ndarray | None = None,
    normal: np.ndarray | None = None,
    basis: np.ndarray | None = None,
) -> np.ndarray:
    """In-plane coordinates of 3D points.

    Parameters
    ----------
    points : array_like, shape (n, 3)
        Point coordinates, any length unit.
    origin : array_like, shape (3,), optional
        A point of the plane.  Default: the centroid of ``points``.
    normal : array_like, shape (3,), optional
        Plane normal (normalised internally).  If neither ``normal`` nor
        ``basis`` is given, the plane of :func:`best_fit_plane` is used.
    basis : array_like, shape (2, 3), optional
        Orthonormal in-plane axes.  If omitted but ``normal`` is given, an
        arbitrary right-handed basis orthogonal to ``normal`` is built.  If
        both are given they must be consistent (``basis`` orthogonal to
        ``normal``).

    Returns
    -------
    numpy.ndarray, shape (n, 2)
        Coordinates ``(points - origin) @ basis.T`` (same unit as
        ``points``).

    Raises
    ------
    ValueError
        If shapes are wrong, ``normal`` is zero, ``basis`` is not orthonormal
        or is inconsistent with ``normal``.
    """
    pts = _as_points(points, 3)
    if origin is None:
        org = pts.mean(axis=0) if len(pts) else np.zeros(3)
    else:
        org = np.asarray(origin, dtype=np.float64).reshape(-1)
        if org.shape != (3,):
            raise ValueError(f"origin must have shape (3,), got {org.shape}")
    nrm = None
    if normal is not None:
        nrm = np.asarray(normal, dtype=np.float64).reshape(-1)
        if nrm.shape != (3,):
            raise ValueError(f"normal must have shape (3,), got {nrm.shape}")
        length = float(np.linalg.norm(nrm))
        if not np.isfinite(length) or length == 0.0:
            raise ValueError("normal must be a finite non-zero vector")
        nrm = nrm / length
    if basis is not None:
        bas = np.asarray(basis, dtype=np.float64)
        if bas.shape != (2, 3):
            raise ValueError(f"basis must have shape (2, 3), got {bas.shape}")
        if not np.allclose(bas @ bas.T, np.eye(2), atol=1e-8):
            raise ValueError("basis rows must be orthonormal")
        if nrm is not None and np.max(np.abs(bas @ nrm)) > 1e-8:
            raise ValueError("basis must be orthogonal to normal")
    elif nrm is not None:
        bas = _basis_from_normal(nrm)
    else:
        bas = best_fit_plane(pts)[2]
    return (pts - org) @ bas.T


# ---------------------------------------------------------------------------
# topology of planar closed polygons
# ---------------------------------------------------------------------------


def turning_number(points2d: np.ndarray) -> float:
    """Turning number (rotation index) of a closed planar polygon.

    Parameters
    ----------
    points2d : array_like, shape (n, 2)
        Vertices of the closed polygon (last vertex not repeated), any
        length unit.  Consecutive repeated vertices (zero-length edges, up to
        1e-12 times the bounding-box diagonal) are dropped first.

    Returns
    -------
    float
        Sum of the exterior angles (each in ``(-pi, pi]``) divided by
        ``2 pi`` (dimensionless).  ``1`` for a counterclockwise circle,
        ``-1`` clockwise, ``3`` for a three-times-covered circle, ``0`` for a
        figure-eight; an integer up to rounding error (~``n * 1e-16``) for any
        polygon without exact reversals (cusps).  ``0.0`` for fewer than two
        distinct vertices.
    """
    pts = _drop_repeated(_as_points(points2d, 2, "points2d"))
    if len(pts) < 2:
        return 0.0
    edges = np.roll(pts, -1, axis=0) - pts
    nxt = np.roll(edges, -1, axis=0)
    cross = edges[:, 0] * nxt[:, 1] - edges[:, 1] * nxt[:, 0]
    dot = np.einsum("ij,ij->i", edges, nxt)
    ang = np.arctan2(cross, dot)
    # arctan2 returns -pi for (-0.0, negative); the convention is (-pi, pi].
    ang = np.where(ang <= -np.pi, np.pi, ang)
    return float(ang.sum() / (2.0 * np.pi))


def _winding_numbers(poly: np.ndarray, queries: np.ndarray) -> np.ndarray:
    """Winding numbers of a closed polygon around many query points.

    Sunday's crossing-count algorithm: an upward edge with ``ay <= qy < by`` and the
    query on its left adds one, a downward edge with ``by <= qy < ay`` and the query on
    its right subtracts one. Only the (edge, query) pairs whose ``y`` ranges overlap are
    formed (queries sorted by ``y``, each edge's range found by binary search), so the
    cost is the number of such pairs, not ``len(poly) * len(queries)``; the predicate and
    its arithmetic are the plain algorithm's.

    Parameters
    ----------
    poly : numpy.ndarray, shape (n, 2)
        Closed polygon, last vertex not repeated.
    queries : numpy.ndarray, shape (m, 2)
        Query points.

    Returns
    -------
    numpy.ndarray of int64, shape (m,)
    """
    m = len(queries)
    wn = np.zeros(m, dtype=np.int64)
    if len(poly) < 2 or m == 0:
        return wn
    a = np.asarray(poly, dtype=np.float64)
    b = np.roll(a, -1, axis=0)
    order = np.argsort(queries[:, 1], kind="stable")
    qs = queries[order]
    qy_sorted = qs[:, 1]
    ay, by = a[:, 1], b[:, 1]
    upward = ay < by
    low = np.where(upward, ay, by)
    high = np.where(upward, by, ay)
    # queries with low <= qy < high, as a range of the sorted queries
    first = np.searchsorted(qy_sorted, low, side="left")
    last = np.searchsorted(qy_sorted, high, side="left")
    counts = np.maximum(last - first, 0)
    total = int(counts.sum())
    if total == 0:
        return wn
    edge = np.repeat(np.arange(len(a)), counts)
    offsets = np.cumsum(counts) - counts
    q = np.arange(total) - np.repeat(offsets, counts) + np.repeat(first, counts)
    ax, ay_, bx, by_ = a[edge, 0], a[edge, 1], b[edge, 0], b[edge, 1]
    qx, qy = qs[q, 0], qs[q, 1]
    is_left = (bx - ax) * (qy - ay_) - (qx - ax) * (by_ - ay_)
    up = upward[edge]
    contrib = np.where(up, (is_left > 0).astype(np.int64), -(is_left < 0).astype(np.int64))
    wn[order] = np.bincount(q, weights=contrib, minlength=m).astype(np.int64)
    return wn


def _winding_numbers_dense(poly: np.ndarray, queries: np.ndarray) -> np.ndarray:
    """The plain all-pairs version of :func:`_winding_numbers` (the reference it is tested against)."""
    m = len(queries)
    wn = np.zeros(m, dtype=np.int64)
    if len(poly) < 2 or m == 0:
        return wn
    a = poly
    b = np.roll(poly, -1, axis=0)
    qx = queries[:, 0][:, None]
    qy = queries[:, 1][:, None]
    step = max(1, _PAIR_BLOCK // max(m, 1))
    for start in range(0, len(a), step):
        ax = a[start : start + step, 0][None, :]
        ay = a[start : start + step, 1][None, :]
        bx = b[start : start + step, 0][None, :]
        by = b[start : start + step, 1][None, :]
        is_left = (bx - ax) * (qy - ay) - (qx - ax) * (by - ay)
        up = (ay <= qy) & (by > qy) & (is_left > 0)
        down = (ay > qy) & (by <= qy) & (is_left < 0)
        wn += up.sum(axis=1) - down.sum(axis=1)
    return wn


def winding_number(points2d: np.ndarray, query: np.ndarray) -> int:
    """Winding number of a closed planar polygon around a point.

    Parameters
    ----------
    points2d : array_like, shape (n, 2)
        Vertices of the closed polygon (last vertex not repeated).
    query : array_like, shape (2,)
        Query point (same unit as ``points2d``).

    Returns
    -------
    int
        Number of counterclockwise turns of the polygon around ``query``
        (negative for clockwise).  Unspecified if ``query`` lies on the
        polygon.
    """
    pts = _as_points(points2d, 2, "points2d")
    q = np.asarray(query, dtype=np.float64).reshape(-1)
    if q.shape != (2,):
        raise ValueError(f"query must have shape (2,), got {q.shape}")
    return int(_winding_numbers(pts, q[None, :])[0])


def _signed_area(pts: np.ndarray) -> float:
    """Shoelace signed area of a closed polygon (positive counterclockwise)."""
    x = pts[:, 0] - pts[:, 0].mean()
    y = pts[:, 1] - pts[:, 1].mean()
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def filled_area(points2d: np.ndarray, grid_size: float | None = None) -> float:
    """Area of the region filled by a closed planar curve.

    The filled region is the union of the bounded faces of the planar
    arrangement formed by the curve whose winding number is non-zero, i.e.
    the union of the interiors of its loops.  Overlapping coverings count
    once: a three-times-covered circle of radius ``r`` fills ``pi r**2``
    (up to polygonisation error), a figure-eight fills the sum of its two
    lobes, and a region of winding number 0 enclosed by the curve is a hole.

    Parameters
    ----------
    points2d : array_like, shape (n, 2)
        Vertices of the closed polygon (last vertex not repeated), any
        length unit.
    grid_size : float, optional
        Snapping grid (same unit as ``points2d``) used for non-simple
        curves so that nearly coincident coverings become exactly
        coincident.  Default: ``1e-7`` times the bounding-box diagonal.

    Returns
    -------
    float
        Filled area (unit squared).  ``0.0`` for degenerate input (fewer
        than three distinct vertices, or zero extent).

    Notes
    -----
    If the polygon is simple (no self-intersections), the result is the
    absolute shoelace area, exact to rounding.  Otherwise the coordinates
    are snapped with :func:`shapely.set_precision`, the closed line string
    is noded with snap-rounding (:func:`shapely.unary_union` with
    ``grid_size``), :func:`shapely.polygonize` yields the faces, each face
    is classified by the winding number of the snapped polygon at
    ``face.point_on_surface()``, and the area of the union of the faces with
    non-zero winding number is returned.  The snapping perturbs the result
    by at most about ``grid_size`` times the curve's length.
    """
    pts = _drop_repeated(_as_points(points2d, 2, "points2d"))
    if len(pts) < 3:
        return 0.0
    diag = _bbox_diagonal(pts)
    if diag == 0.0:
        return 0.0
    import shapely

    closed = np.vstack([pts, pts[:1]])
    line = shapely.LineString(closed)
    if shapely.is_simple(line):
        return abs(_signed_area(pts))

    grid = _GRID_RTOL * diag if grid_size is None else float(grid_size)
    if not np.isfinite(grid) or grid < 0.0:
        raise ValueError("grid_size must be a finite non-negative number")
    snapped = shapely.set_precision(line, grid) if grid > 0.0 else line
    if snapped.is_empty:
        return 0.0
    snapped_pts = _drop_repeated(shapely.get_coordinates(snapped)[:-1], rtol=0.0)
    if len(snapped_pts) < 3:
        return 0.0
    noded = shapely.unary_union(snapped, grid_size=grid if grid > 0.0 else None)
    faces = shapely.get_parts(shapely.polygonize(shapely.get_parts(noded)))
    if len(faces) == 0:
        return 0.0
    faces = faces[shapely.area(faces) > 0.0]
    if len(faces) == 0:
        return 0.0
    reps = shapely.get_coordinates(shapely.point_on_surface(faces))
    wn = _winding_numbers(snapped_pts, reps)
    kept = faces[wn != 0]
    if len(kept) == 0:
        return 0.0
    # the faces of the planar arrangement have disjoint interiors: the area of their union
    # is the sum of their areas (summing *loop* areas would double count; faces do not)
    return float(np.sum(shapely.area(kept)))


def packing_ratio(
    folded_points: np.ndarray, deployed_area: float, grid_size: float | None = None
) -> float:
    """Filled area of a folded ring relative to its deployed area.

    Parameters
    ----------
    folded_points : array_like, shape (n, 3)
        Centreline of the folded ring (closed, last point not repeated).
    deployed_area : float
        Reference area (unit squared), e.g. ``pi R**2`` for a ring of radius
        ``R`` -- or better the area of the same polygonisation; must be
        positive.
    grid_size : float, optional
        Passed to :func:`filled_area`.

    Returns
    -------
    float
        ``filled_area(project_to_plane(folded_points)) / deployed_area``
        (dimensionless), the projection being onto the folded ring's own
        best-fit plane.
    """
    area0 = float(deployed_area)
    if not np.isfinite(area0) or area0 <= 0.0:
        raise ValueError("deployed_area must be a finite positive number")
    pts2d = project_to_plane(folded_points)
    return filled_area(pts2d, grid_size=grid_size) / area0


def loop_count(points: np.ndarray) -> int:
    """Number of loops of a (nearly planar) closed curve.

    Parameters
    ----------
    points : array_like, shape (n, 3)
        Closed centreline, last point not repeated.

    Returns
    -------
    int
        ``round(|turning_number|)`` of the curve projected onto its
        best-fit plane: 1 for an unfolded ring, 3 for a ring folded into
        three coincident loops, 0 for a figure-eight.
    """
    return int(round(abs(turning_number(project_to_plane(points)))))


# ---------------------------------------------------------------------------
# self-contact detection
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Contact:
    """A place where the closed centreline comes close to itself while crossing.

    Attributes
    ----------
    i, j : int
        Indices of the two segments (``i < j``); segment ``k`` joins
        ``points[k]`` to ``points[(k + 1) % n]``.
    distance : float
        Minimum distance between the two segments (length unit of the input).
    angle : float
        Angle between the segments' (unoriented) directions, radians in
        ``[0, pi/2]``.
    point : numpy.ndarray, shape (3,)
        Midpoint of the two closest points (read-only; excluded from
        equality and hashing).
    """

    i: int
    j: int
    distance: float
    angle: float
    point: np.ndarray = field(compare=False)

    def __post_init__(self) -> None:
        pt = np.array(self.point, dtype=np.float64).reshape(-1)
        pt.setflags(write=False)
        object.__setattr__(self, "point", pt)


def _segment_distances(
    p1: np.ndarray, d1: np.ndarray, p2: np.ndarray, d2: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closest points between pairs of 3D segments (vectorised).

    Segments are ``p1 + s d1`` and ``p2 + t d2`` with ``s, t`` in [0, 1];
    all segments must have non-zero length.  Algorithm of Ericson,
    *Real-Time Collision Detection*, section 5.1.9.

    Parameters
    ----------
    p1, d1, p2, d2 : numpy.ndarray, shape (m, 3)

    Returns
    -------
    dist : numpy.ndarray, shape (m,)
        Minimum distances.
    c1, c2 : numpy.ndarray, shape (m, 3)
        Closest points on the first and second segments.
    """
    r = p1 - p2
    a = np.einsum("ij,ij->i", d1, d1)
    e = np.einsum("ij,ij->i", d2, d2)
    b = np.einsum("ij,ij->i", d1, d2)
    c = np.einsum("ij,ij->i", d1, r)
    f = np.einsum("ij,ij->i", d2, r)
    denom = a * e - b * b
    nonpar = denom > 1e-12 * a * e
    s = np.zeros_like(a)
    np.divide(b * f - c * e, denom, out=s, where=nonpar)
    s = np.clip(s, 0.0, 1.0)
    t = (b * s + f) / e
    low = t < 0.0
    high = t > 1.0
    t = np.clip(t, 0.0, 1.0)
    s = np.where(low, np.clip(-c / a, 0.0, 1.0), s)
    s = np.where(high, np.clip((b - c) / a, 0.0, 1.0), s)
    c1 = p1 + s[:, None] * d1
    c2 = p2 + t[:, None] * d2
    dist = np.linalg.norm(c1 - c2, axis=1)
    return dist, c1, c2


def _merge_hits(
    hi: np.ndarray, hj: np.ndarray, hd: np.ndarray, n: int
) -> np.ndarray:
    """Cluster hit pairs and return the index of the closest pair per cluster.

    Two hits ``(i, j)`` and ``(i', j')`` are adjacent when (cyclically)
    ``|i - i'| <= 2`` and ``|j - j'| <= 2`` (or with the roles of the two
    segments swapped).  Clusters are the connected components, found by
    vectorised label propagation with pointer jumping.

    Parameters
    ----------
    hi, hj : numpy.ndarray of int, shape (h,)
        Segment indices of the hits, ``hi < hj``, unique pairs.
    hd : numpy.ndarray, shape (h,)
        Distances of the hits.
    n : int
        Number of segments (for cyclic index differences).

    Returns
    -------
    numpy.ndarray of int, shape (c,)
        Indices into the hits of the closest pair of each cluster, sorted by
        ``(hi, hj)``.
    """
    h = len(hi)
    hi = hi.astype(np.int64)
    hj = hj.astype(np.int64)
    keys = hi * n + hj
    order = np.argsort(keys, kind="stable")
    skeys = keys[order]
    src: list[np.ndarray] = []
    dst: list[np.ndarray] = []
    for da in range(-2, 3):
        for db in range(-2, 3):
            if da == 0 and db == 0:
                continue
            u = (hi + da) % n
            v = (hj + db) % n
            k = np.minimum(u, v) * n + np.maximum(u, v)
            pos = np.minimum(np.searchsorted(skeys, k), h - 1)
            match = (skeys[pos] == k) & (u != v)
            src.append(np.nonzero(match)[0])
            dst.append(order[pos[match]])
    eu = np.concatenate(src)
    ev = np.concatenate(dst)
    lab = np.arange(h)
    while True:
        old = lab.copy()
        np.minimum.at(lab, eu, lab[ev])
        np.minimum.at(lab, ev, lab[eu])
        while True:
            jumped = lab[lab]
            if np.array_equal(jumped, lab):
                break
            lab = jumped
        if np.array_equal(lab, old):
            break
    # closest hit of each cluster: sort by (label, distance), take the first
    by = np.lexsort((hd, lab))
    first = np.ones(h, dtype=bool)
    first[1:] = lab[by][1:] != lab[by][:-1]
    best = by[first]
    return best[np.lexsort((hj[best], hi[best]))]


def _pair_tests(ii, jj, mid, unit, length, valid, arc, total, sec, min_arc, cos_max):
    """The cheap tests of :func:`find_self_contacts` on pairs ``(ii, jj)``: which may touch."""
    keep = valid[ii] & valid[jj]
    sep = np.abs(arc[jj] - arc[ii])
    sep = np.minimum(sep, total - sep)
    keep &= sep > min_arc
    reach = sec + 0.5 * (length[ii] + length[jj])
    dist2 = np.zeros(len(ii))
    for ax in range(3):
        dist2 += (mid[ii, ax] - mid[jj, ax]) ** 2
    keep &= dist2 < reach**2
    if cos_max is not None:
        keep &= np.abs(np.einsum("ij,ij->i", unit[ii], unit[jj])) < cos_max
    return ii[keep], jj[keep]


def _contact_candidates(mid, unit, length, valid, arc, total, sec, min_arc, cos_max):
    """Segment pairs ``i < j`` (in ``(i, j)`` order) that pass the cheap tests: the midpoints
    within the largest reach come from a cell list (:func:`ringfold.pairs.close_pairs`), so
    the cost is near-linear in ``n``."""
    from .pairs import close_pairs

    ii, jj = close_pairs(mid, (sec + float(length.max())) * (1.0 + 1e-9))
    return _pair_tests(ii, jj, mid, unit, length, valid, arc, total, sec, min_arc, cos_max)


def _contact_candidates_dense(mid, unit, length, valid, arc, total, sec, min_arc, cos_max):
    """The all-pairs version of :func:`_contact_candidates` (the reference it is tested against),
    in blocks of about ``_PAIR_BLOCK`` pairs."""
    n = len(mid)
    out_i, out_j = [], []
    rows = max(1, _PAIR_BLOCK // n)
    for start in range(0, n, rows):
        bi = np.arange(start, min(n, start + rows))
        ii, jj = np.nonzero(np.arange(n)[None, :] > bi[:, None])
        ii, jj = _pair_tests(bi[ii], jj, mid, unit, length, valid, arc, total, sec, min_arc, cos_max)
        out_i.append(ii)
        out_j.append(jj)
    return np.concatenate(out_i).astype(np.int64), np.concatenate(out_j).astype(np.int64)


def find_self_contacts(
    points: np.ndarray,
    section_size: float,
    min_arc_separation: float | None = None,
    max_parallel_angle: float = float(np.deg2rad(30.0)),
) -> list[Contact]:
    """Places where a closed 3D centreline passes through itself.

    A pair of segments of the closed polyline is a *hit* if

    * their arc-length separation (between segment midpoints, measured the
      shorter way round the closed curve) exceeds ``min_arc_separation``,
    * their minimum distance is below ``section_size``, and
    * the angle between their (unoriented) directions exceeds
      ``max_parallel_angle``.

    Nearly parallel or antiparallel close strands are stacked layers lying
    in contact, not the strip passing through itself, and are not reported.
    Clusters of adjacent hits (``|i - i'| <= 2`` and ``|j - j'| <= 2``,
    indices taken cyclically) are merged into a single contact, the closest
    pair of the cluster.

    Parameters
    ----------
    points : array_like, shape (n, 3)
        Closed centreline (last point not repeated), any length unit.
    section_size : float
        Cross-section size of the strip (same unit), i.e. the centreline
        distance below which two strands interpenetrate; positive.
    min_arc_separation : float, optional
        Minimum arc length (same unit) between two segments for them to be
        considered.  Default: ``3 * section_size + 2 * max_segment_length``.
    max_parallel_angle : float, optional
        Angle (radians, in ``[0, pi/2]``) up to which close strands are
        considered parallel layers.  Default: 30 degrees.

    Returns
    -------
    list of Contact
        Sorted by ``(i, j)``.  Zero-length segments are ignored.

    Notes
    -----
    Candidate pairs are the segments whose midpoints lie within the largest
    reach (``section_size`` plus the longest segment), from a cell list; the
    arc-separation, midpoint-distance and angle tests prune them before the
    exact segment--segment distance is computed.  Cost is near-linear in ``n``
    for curves whose strands are not all bunched together.
    """
    pts = _as_points(points, 3)
    sec = float(section_size)
    if not np.isfinite(sec) or sec <= 0.0:
        raise ValueError("section_size must be a finite positive number")
    mpa = float(max_parallel_angle)
    if not np.isfinite(mpa):
        raise ValueError("max_parallel_angle must be finite")
    n = len(pts)
    if n < 4:
        return []
    d = np.roll(pts, -1, axis=0) - pts
    length = np.linalg.norm(d, axis=1)
    total = float(length.sum())
    valid = length > _REPEAT_RTOL * _bbox_diagonal(pts)
    if min_arc_separation is None:
        min_arc = 3.0 * sec + 2.0 * float(length.max())
    else:
        min_arc = float(min_arc_separation)
    unit = np.zeros_like(d)
    np.divide(d, length[:, None], out=unit, where=valid[:, None])
    mid = pts + 0.5 * d
    arc = np.cumsum(length) - 0.5 * length  # arc length at segment midpoints
    cos_max = float(np.cos(np.clip(mpa, 0.0, np.pi / 2)))
    strict_angle = mpa >= 0.0  # a negative threshold accepts every angle
    ii, jj = _contact_candidates(mid, unit, length, valid, arc, total, sec, min_arc,
                                 cos_max if strict_angle else None)
    if not len(ii):
        return []
    dist, c1, c2 = _segment_distances(pts[ii], d[ii], pts[jj], d[jj])
    close = dist < sec
    if not np.any(close):
        return []
    hi, hj, hd = ii[close], jj[close], dist[close]
    hp = 0.5 * (c1[close] + c2[close])
    ha = np.arccos(np.clip(np.abs(np.einsum("ij,ij->i", unit[hi], unit[hj])), 0.0, 1.0))
    return [
        Contact(i=int(hi[k]), j=int(hj[k]), distance=float(hd[k]),
                angle=float(ha[k]), point=hp[k])
        for k in _merge_hits(hi, hj, hd, n)
    ]


def self_intersects(points: np.ndarray, section_size: float, **kw: float | None) -> bool:
    """Whether a closed 3D centreline passes through itself.

    Parameters
    ----------
    points : array_like, shape (n, 3)
        Closed centreline (last point not repeated), any length unit.
    section_size : float
        Cross-section size of the strip (same unit).
    **kw
        ``min_arc_separation`` and ``max_parallel_angle``, passed to
        :func:`find_self_contacts`.

    Returns
    -------
    bool
        ``True`` if :func:`find_self_contacts` reports at least one contact.
    """
    return len(find_self_contacts(points, section_size, **kw)) > 0


# ---------------------------------------------------------------------------
# passages of a moving centreline through itself
# ---------------------------------------------------------------------------

#: Strands meeting at less than this angle (radians) are layers sliding along each
#: other: the side they lie on is not defined well enough to tell a passage.
_PASSAGE_MIN_ANGLE = float(np.deg2rad(5.0))

#: Signed distances between the two strands' lines below this fraction of the longest
#: segment count as touching, not as lying on one side (a zero-thickness model's folded
#: loops lie exactly on top of each other; touching is not passing through).
_PASSAGE_TOUCH_RTOL = 1e-7

#: Four instants of the motion between two frames that fix the signed volume's cubic, and
#: the grid on which its sign changes are looked for (then refined by bisection).
_PASSAGE_FIT_AT = np.linspace(0.0, 1.0, 4)
_PASSAGE_FIT = np.linalg.inv(np.vander(_PASSAGE_FIT_AT, 4, increasing=True))
_PASSAGE_GRID = np.linspace(0.0, 1.0, 17)


@dataclass(frozen=True)
class Passage:
    """Two strands of a moving closed centreline passing through each other.

    Attributes
    ----------
    frame : int
        Index of the later of the two frames between which it happens.
    i, j : int
        The two segments (``i < j``; segment ``k`` joins ``points[k]`` to
        ``points[(k + 1) % n]``).
    fraction : float
        Where in the straight-line motion from frame ``frame - 1`` to ``frame``
        the two segments meet, in (0, 1).
    point : numpy.ndarray, shape (3,)
        Where they meet (input length unit; excluded from equality and hashing).
    """

    frame: int
    i: int
    j: int
    fraction: float
    point: np.ndarray = field(compare=False)


def _triple(P0, D, i, j, tau):
    """Signed volume ``((a1 - a0) x (b1 - b0)) . (b0 - a0)`` of segment pairs ``(i, j)``
    of the polyline ``P0 + tau D`` (closed; ``tau`` per pair)."""
    n = len(P0)
    t = tau[:, None]
    a0 = P0[i] + t * D[i]
    a1 = P0[(i + 1) % n] + t * D[(i + 1) % n]
    b0 = P0[j] + t * D[j]
    b1 = P0[(j + 1) % n] + t * D[(j + 1) % n]
    return np.einsum("ij,ij->i", np.cross(a1 - a0, b1 - b0), b0 - a0), a0, a1 - a0, b0, b1 - b0


def _line_separation(P: np.ndarray, i: int, j: int) -> float:
    """Signed distance between the lines of segments ``i`` and ``j`` of the closed
    polyline ``P`` (sign of ``((a1 - a0) x (b1 - b0)) . (b0 - a0)``; 0 if parallel)."""
    n = len(P)
    a = P[(i + 1) % n] - P[i]
    b = P[(j + 1) % n] - P[j]
    c = np.cross(a, b)
    cn = float(np.linalg.norm(c))
    return float(np.dot(c, P[j] - P[i]) / cn) if cn > 0.0 else 0.0


def _clear_sides(frames, k: int, i: int, j: int, clearance: float, reach: int) -> bool:
    """Whether the lines of segments ``i``, ``j`` lie more than ``clearance`` apart on
    opposite sides somewhere before frame ``k`` (from ``k - 1`` back) and from frame ``k``
    on, within ``reach`` frames either way."""
    before = next((d for q in range(k - 1, max(-1, k - 1 - reach), -1)
                   if abs(d := _line_separation(frames[q], i, j)) > clearance), 0.0)
    after = next((d for q in range(k, min(len(frames), k + reach))
                  if abs(d := _line_separation(frames[q], i, j)) > clearance), 0.0)
    return before * after < 0.0


def find_passages(frames, min_index_separation: int = 3, clearance: float = 0.0,
                  reach: int = 50) -> list[Passage]:
    """The places where a closed centreline moving through ``frames`` passes through itself.

    Between two consecutive frames every node moves on a straight line. Two segments pass
    through each other when the signed volume of their four end points changes sign
    while the point where their lines meet lies on both segments: the strands have
    swapped sides without going round each other, which a solid strip cannot do. Strands
    that come to touch (a zero-thickness model's coincident loops) and strands nearly
    parallel (layers sliding along each other, within 5 degrees) are not passages.

    Parameters
    ----------
    frames : sequence of array_like, each of shape (n, 3)
        The closed centreline (last point not repeated) at successive instants, same
        ``n`` and node order in every frame, any length unit.
    min_index_separation : int
        Segments closer than this along the ring (cyclically, in segments) are not
        compared (neighbours share nodes); at least 2.
    clearance : float
        Only passages where the two strands' lines lie more than this far apart on one
        side before and on the other side after count (looked for up to ``reach`` frames
        either way; same length unit): strands of a model without thickness that drift
        through each other by less (lying on each other, within round-off or within a
        fraction of the strip's thickness) have not clearly swapped sides. 0: every sign
        change counts.
    reach : int
        How many frames before and after a sign change ``clearance`` is looked for.

    Returns
    -------
    list of Passage
        Sorted by frame, then segments. Each sign change on each candidate pair is
        found if the motion between two frames changes the sign at most once per third
        of the interval (frames close enough to follow the motion).

    Notes
    -----
    Candidate pairs come from a cell list of the segment midpoints of the earlier frame,
    within the longest segment plus twice the largest node displacement (two segments
    that meet during the motion are never farther apart at its start), less those whose
    swept boxes do not overlap: the cost grows about linearly with ``n`` per frame pair.
    """
    if int(min_index_separation) < 2:
        raise ValueError(f"min_index_separation must be at least 2, got {min_index_separation}")
    if not (math.isfinite(clearance) and clearance >= 0.0) or int(reach) < 1:
        raise ValueError(f"clearance must be finite and >= 0 and reach >= 1, got {clearance!r} and {reach!r}")
    sep = int(min_index_separation)
    frames = [_as_points(f, 3, "frame") for f in frames]
    if not frames:
        return []
    n = len(frames[0])
    if any(len(f) != n for f in frames):
        raise ValueError("every frame must have the same number of points")
    if n < 2 * sep + 2:
        return []
    from .pairs import close_pairs

    # every frame's quantities at once: the next node of each, the longest segment, each
    # motion's largest displacement, the segment midpoints and the boxes each segment sweeps
    F = np.stack(frames)
    R = np.roll(F, -1, axis=1)
    longest = np.max(np.linalg.norm(R - F, axis=2), axis=1)
    motion = F[1:] - F[:-1]
    moves = np.max(np.linalg.norm(motion, axis=2), axis=1)
    middles = 0.5 * (F + R)
    # a segment sweeps the convex hull of its four end positions: pairs whose boxes round
    # those hulls do not overlap never meet
    boxes_lo = np.minimum(np.minimum(F[:-1], R[:-1]), np.minimum(F[1:], R[1:]))
    boxes_hi = np.maximum(np.maximum(F[:-1], R[:-1]), np.maximum(F[1:], R[1:]))
    out: list[Passage] = []
    for k in range(1, len(frames)):
        P0, D = F[k - 1], motion[k - 1]
        seg = max(float(longest[k - 1]), float(longest[k]))
        move = float(moves[k - 1])
        if move == 0.0:
            continue
        i, j = close_pairs(middles[k - 1], seg + 2.0 * move)
        if not len(i):
            continue
        gap = np.minimum(j - i, n - (j - i))
        i, j = i[gap >= sep], j[gap >= sep]
        box_lo, box_hi = boxes_lo[k - 1], boxes_hi[k - 1]
        for axis in range(3):  # the boxes overlap along every axis (pairs thinned axis by axis)
            lo, hi = box_lo[:, axis], box_hi[:, axis]
            meet = (lo[i] <= hi[j]) & (lo[j] <= hi[i])
            i, j = i[meet], j[meet]
        if not len(i):
            continue
        touch = _PASSAGE_TOUCH_RTOL * seg
        # the signed volume is a cubic in tau: its coefficients from four samples (one
        # call for all four), then its signs on a fine grid (a sample where the strands
        # touch takes no side)
        count = len(i)
        volumes, _, a, _, b = _triple(P0, D, np.tile(i, 4), np.tile(j, 4), np.repeat(_PASSAGE_FIT_AT, count))
        coef = _PASSAGE_FIT @ volumes.reshape(4, count)  # rows: tau^0 .. tau^3
        a, b = a[:count], b[:count]  # segment lengths at the start of the motion set the scale
        scale = touch * np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1)
        grid = _PASSAGE_GRID[:, None]
        vol = coef[0] + grid * (coef[1] + grid * (coef[2] + grid * coef[3]))
        sign = np.where(np.abs(vol) > scale, np.sign(vol), 0.0)
        rows = np.arange(len(_PASSAGE_GRID))[:, None]
        last = np.maximum.accumulate(np.where(sign != 0.0, rows, -1), axis=0)  # last side taken
        prev = np.vstack([np.full((1, len(i)), -1), last[:-1]])
        cols = np.arange(len(i))[None, :]
        prev_sign = np.where(prev >= 0, sign[np.maximum(prev, 0), cols], 0.0)
        q_hi, m = np.nonzero((sign != 0.0) & (prev_sign != 0.0) & (sign != prev_sign))
        if not len(m):
            continue
        q_lo = prev[q_hi, m]
        ci, cj, cc = i[m], j[m], coef[:, m]
        lo, hi = _PASSAGE_GRID[q_lo], _PASSAGE_GRID[q_hi]
        s_lo = sign[q_lo, m]
        for _ in range(52):
            mid = 0.5 * (lo + hi)
            v = cc[0] + mid * (cc[1] + mid * (cc[2] + mid * cc[3]))
            same = np.sign(v) == s_lo
            lo, hi = np.where(same, mid, lo), np.where(same, hi, mid)
        tau = 0.5 * (lo + hi)
        _, a0, a, b0, b = _triple(P0, D, ci, cj, tau)
        cross = np.cross(a, b)
        cn = np.linalg.norm(cross, axis=1)
        sin = cn / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
        w = b0 - a0
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.einsum("ij,ij->i", np.cross(w, b), cross) / cn ** 2
            r = np.einsum("ij,ij->i", np.cross(w, a), cross) / cn ** 2
        hit = (sin > np.sin(_PASSAGE_MIN_ANGLE)) & (s >= 0.0) & (s <= 1.0) & (r >= 0.0) & (r <= 1.0)
        for h in np.flatnonzero(hit):
            if clearance > 0.0 and not _clear_sides(frames, k, int(ci[h]), int(cj[h]), clearance, reach):
                continue
            out.append(Passage(frame=k, i=int(ci[h]), j=int(cj[h]), fraction=float(tau[h]),
                               point=a0[h] + s[h] * a[h]))
    out.sort(key=lambda p: (p.frame, p.i, p.j))
    return out
