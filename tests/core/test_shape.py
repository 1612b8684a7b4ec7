"""Tests for :mod:`ringfold.shape`."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import shapely

from ringfold import shape
from ringfold.shape import (
    Contact,
    best_fit_plane,
    filled_area,
    find_self_contacts,
    loop_count,
    packing_ratio,
    planarity,
    project_to_plane,
    self_intersects,
    turning_number,
    winding_number,
)

# ---------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------


def circle(n: int, radius: float = 1.0, turns: int = 1, phase: float = 0.0) -> np.ndarray:
    """``n`` points on a circle traversed ``turns`` times (negative: clockwise)."""
    t = phase + 2.0 * np.pi * turns * np.arange(n) / n
    return radius * np.c_[np.cos(t), np.sin(t)]


def ngon_area(n: int, radius: float) -> float:
    """Exact area of the regular n-gon inscribed in a circle of ``radius``."""
    return 0.5 * n * radius**2 * np.sin(2.0 * np.pi / n)


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """Uniformly random proper rotation matrix (3, 3)."""
    q, r = np.linalg.qr(rng.standard_normal((3, 3)))
    q *= np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def lift(points2d: np.ndarray, rot: np.ndarray, shift: np.ndarray) -> np.ndarray:
    """Embed planar points in 3D (z = 0) and apply a rigid motion."""
    p = np.c_[points2d, np.zeros(len(points2d))]
    return p @ rot.T + shift


def perimeter(points: np.ndarray) -> float:
    return float(np.linalg.norm(np.roll(points, -1, axis=0) - points, axis=1).sum())


def snap_bound(points2d: np.ndarray) -> float:
    """Bound on the area change caused by filled_area's default snapping.

    Snap rounding moves every part of the curve by at most a grid diagonal
    (grid = 1e-7 * bbox diagonal), so the filled region's boundary moves by at
    most that much and the area changes by at most (curve length) * sqrt(2) *
    grid (plus a negligible O(grid**2) term, absorbed by the factor 2).
    """
    grid = 1e-7 * float(np.linalg.norm(np.ptp(points2d, axis=0)))
    return 2.0 * np.sqrt(2.0) * grid * perimeter(points2d)


def gerono(n: int, a: float = 0.5, phase: float = 0.0) -> np.ndarray:
    """Figure-eight (lemniscate of Gerono) x = sin t, y = a sin t cos t."""
    t = phase + 2.0 * np.pi * np.arange(n) / n
    return np.c_[np.sin(t), a * np.sin(t) * np.cos(t)]


# ---------------------------------------------------------------------------
# plane fitting
# ---------------------------------------------------------------------------


def test_best_fit_plane_frame_is_orthonormal_and_right_handed() -> None:
    rng = np.random.default_rng(1)
    rot = random_rotation(rng)
    pts = lift(circle(50, 2.0), rot, np.array([1.0, -2.0, 3.0]))
    origin, normal, basis = best_fit_plane(pts)
    # Pure rounding on O(1) numbers: 1e-12 is generous.
    assert origin.shape == (3,) and normal.shape == (3,) and basis.shape == (2, 3)
    np.testing.assert_allclose(origin, [1.0, -2.0, 3.0], atol=1e-12)
    np.testing.assert_allclose(basis @ basis.T, np.eye(2), atol=1e-12)
    np.testing.assert_allclose(np.cross(basis[0], basis[1]), normal, atol=1e-12)
    # The true normal is the rotated z axis; the circle runs counterclockwise
    # about it, so the orientation convention must pick +rot[:, 2].
    np.testing.assert_allclose(normal, rot[:, 2], atol=1e-12)
    # Reversing the traversal flips the normal (orientation convention).
    _, normal_rev, _ = best_fit_plane(pts[::-1])
    np.testing.assert_allclose(normal_rev, -rot[:, 2], atol=1e-12)


def test_planarity_of_saddle_curve_matches_analytic_value() -> None:
    # (cos t, sin t, h cos 2t): by symmetry the best-fit plane is z = 0; for
    # n uniform samples (n > 4) mean(cos^2 2t) = 1/2 exactly, so the RMS
    # distances are h/sqrt(2) and sqrt(1 + h^2/2).
    h, n = 0.3, 400
    t = 2.0 * np.pi * np.arange(n) / n
    pts = np.c_[np.cos(t), np.sin(t), h * np.cos(2 * t)]
    expected = (h / np.sqrt(2.0)) / np.sqrt(1.0 + h**2 / 2.0)
    assert planarity(pts) == pytest.approx(expected, rel=1e-12)


def test_rotated_square_area_and_planarity() -> None:
    rng = np.random.default_rng(2)
    side = 2.0
    s = np.linspace(-1.0, 1.0, 10, endpoint=False)
    one = np.ones_like(s)
    square = np.vstack(
        [np.c_[s, -one], np.c_[one, s], np.c_[-s, one], np.c_[-one, -s]]
    ) * (side / 2.0)
    pts = lift(square, random_rotation(rng), rng.standard_normal(3))
    # Planar up to rounding of O(1) coordinates.
    assert planarity(pts) < 1e-14
    xy = project_to_plane(pts)
    assert xy.shape == (len(square), 2)
    # A rigid motion preserves area; the simple-polygon path is exact to
    # rounding (1e-12 relative is generous).
    assert filled_area(xy) == pytest.approx(side**2, rel=1e-12)
    assert loop_count(pts) == 1


def test_project_to_plane_with_explicit_frame() -> None:
    pts = np.array([[1.0, 2.0, 5.0], [3.0, -1.0, 5.0], [0.0, 0.0, 7.0]])
    xy = project_to_plane(pts, origin=np.zeros(3), basis=np.eye(3)[:2])
    np.testing.assert_array_equal(xy, pts[:, :2])
    # Only a normal: distances within the plane are preserved exactly for
    # points on the plane z = 5 (rounding only).
    onplane = pts[:2]
    xy2 = project_to_plane(onplane, normal=[0.0, 0.0, 3.0])
    assert np.linalg.norm(xy2[0] - xy2[1]) == pytest.approx(
        np.linalg.norm(onplane[0] - onplane[1]), rel=1e-14
    )
    with pytest.raises(ValueError):
        project_to_plane(pts, basis=np.array([[1.0, 0, 0], [1.0, 1.0, 0]]))
    with pytest.raises(ValueError):
        project_to_plane(pts, normal=[1.0, 0, 0], basis=np.eye(3)[:2])
    with pytest.raises(ValueError):
        project_to_plane(pts[:, :2])


# ---------------------------------------------------------------------------
# turning and winding numbers
# ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("curve", "expected"),
    [
        (circle(100), 1),
        (circle(100)[::-1], -1),
        (circle(300, 0.5, turns=3), 3),
        (circle(301, 0.5, turns=3), 3),  # coverings not vertex-aligned
        (gerono(200), 0),
    ],
)
def test_turning_number(curve: np.ndarray, expected: int) -> None:
    # A sum of n ~ 300 exterior angles: rounding error ~ n * 1e-16 << 1e-9.
    assert abs(turning_number(curve) - expected) < 1e-9


def test_turning_number_drops_repeated_points() -> None:
    c = circle(60)
    rep = np.repeat(c, 3, axis=0)  # every vertex three times
    rep = np.vstack([rep, c[:1]])  # and the first vertex repeated at the end
    assert abs(turning_number(rep) - 1.0) < 1e-9


def test_winding_number() -> None:
    c3 = circle(300, 1.0, turns=3)
    assert winding_number(circle(50), [0.1, -0.2]) == 1
    assert winding_number(circle(50), [1.5, 0.0]) == 0
    assert winding_number(circle(50)[::-1], [0.0, 0.3]) == -1
    assert winding_number(c3, [0.2, 0.1]) == 3
    f8 = gerono(200)
    w_right = winding_number(f8, [0.5, 0.0])
    w_left = winding_number(f8, [-0.5, 0.0])
    assert {w_right, w_left} == {1, -1}


# ---------------------------------------------------------------------------
# filled area
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("n", [16, 200, 2000])
def test_circle_area_equals_inscribed_ngon(n: int) -> None:
    r = 1.7
    area = filled_area(circle(n, r))
    # The polygon is exactly the inscribed n-gon: only rounding error.
    assert area == pytest.approx(ngon_area(n, r), rel=1e-9)
    # ... and it approaches pi r^2 with the polygonisation error
    # pi r^2 - A_n = r^2 (pi - n/2 sin(2 pi/n)) <= r^2 (2 pi^3 / (3 n^2)).
    assert 0.0 < np.pi * r**2 - area <= r**2 * 2.0 * np.pi**3 / (3.0 * n**2)


def test_three_covered_noisy_circle_counts_once() -> None:
    rng = np.random.default_rng(3)
    m, r = 400, 0.8
    one = circle(m, r)
    three = circle(3 * m, r, turns=3) + 1e-10 * rng.standard_normal((3 * m, 2))
    a1 = filled_area(one)
    a3 = filled_area(three)
    # Differences come from the 1e-10 noise (area change ~1e-9) and the
    # snapping (bounded by snap_bound); the triple count would be 3 * a1.
    assert abs(a3 - a1) <= snap_bound(three) + 1e-8
    assert abs(a3 - a1) < 1e-5 * a1


def test_three_covered_circle_with_staggered_vertices() -> None:
    # 3m + 1 points over three turns: the coverings are rotated copies of a
    # near-regular polygon, so the arrangement is full of slivers.  The
    # filled area lies between the area of one covering and pi r^2.
    m, r = 300, 1.0
    pts = circle(3 * m + 1, r, turns=3)
    area = filled_area(pts)
    lower = ngon_area(m, r) * (1.0 - 1e-3)  # each loop has ~m + 1/3 vertices
    assert lower < area < np.pi * r**2
    assert turning_number(pts) == pytest.approx(3.0, abs=1e-9)


@pytest.mark.parametrize("phase", [0.0, 0.5])
def test_figure_eight_area_is_sum_of_lobes(phase: float) -> None:
    n, a = 1000, 0.5
    k = np.arange(n)
    pts = gerono(n, a, phase=2.0 * np.pi * phase / n)
    # Exact polygon lobes: by symmetry the strands cross at the origin (for
    # phase 0 the origin is a vertex of both strands, for phase 1/2 the
    # crossing is inside two segments).
    t = 2.0 * np.pi * (k + phase) / n
    lobes = [pts[(t > 0) & (t < np.pi)], pts[t > np.pi]]
    exact = sum(abs(shape._signed_area(np.vstack([[0.0, 0.0], lobe]))) for lobe in lobes)
    area = filled_area(pts)
    assert abs(area - exact) <= snap_bound(pts)
    # Smooth-curve value: each lobe has area 2a/3; polygonisation error is
    # O(n^-2) relative (1e-4 is loose for n = 1000).
    assert area == pytest.approx(4.0 * a / 3.0, rel=1e-4)
    # The signed (shoelace) area cancels: the lobes have opposite winding.
    assert abs(shape._signed_area(pts)) < 1e-6


def test_annulus_hole_of_winding_zero_is_excluded() -> None:
    # Outer circle counterclockwise, a corridor in, inner circle clockwise,
    # back out along the same corridor (exactly coincident, opposite way).
    big, small, n = 1.0, 0.4, 200
    outer, inner = circle(n, big), circle(n, small)
    pts = np.vstack([outer, outer[:1], inner[:1], inner[:0:-1], inner[:1]])
    expected = ngon_area(n, big) - ngon_area(n, small)
    assert abs(filled_area(pts) - expected) <= snap_bound(pts)


def _winding_by_angles(poly: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Winding numbers by summing subtended angles (independent of shape)."""
    total = np.zeros(len(q))
    nxt = np.roll(poly, -1, axis=0)
    step = 50
    for s in range(0, len(poly), step):
        a = poly[None, s : s + step] - q[:, None]
        b = nxt[None, s : s + step] - q[:, None]
        cross = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
        dot = a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]
        total += np.arctan2(cross, dot).sum(axis=1)
    return np.rint(total / (2.0 * np.pi)).astype(int)


def test_rosette_area_against_raster_bracket() -> None:
    # Trefoil rosette x = sin t + 2 sin 2t, y = cos t - 2 cos 2t: three lobes
    # of winding 1 overlapping in a central region of winding 2.
    n = 300
    t = 2.0 * np.pi * np.arange(n) / n
    pts = np.c_[np.sin(t) + 2 * np.sin(2 * t), np.cos(t) - 2 * np.cos(2 * t)]
    area = filled_area(pts)

    # Raster of pixel centres with spacing h.  A pixel whose centre is more
    # than h/sqrt(2) from the polygon contains no part of it, hence has a
    # constant winding number: it is certainly inside or outside.  So the
    # exact polygon area lies in [certain_inside, certain_inside + uncertain]
    # pixel areas -- a rigorous bracket, not a statistical estimate.
    lo, hi = pts.min(axis=0) - 0.05, pts.max(axis=0) + 0.05
    h = 0.025
    xs = np.arange(lo[0] + h / 2, hi[0], h)
    ys = np.arange(lo[1] + h / 2, hi[1], h)
    gx, gy = np.meshgrid(xs, ys)
    q = np.c_[gx.ravel(), gy.ravel()]
    inside = _winding_by_angles(pts, q) != 0
    ring = shapely.LinearRing(pts)
    uncertain = shapely.dwithin(ring, shapely.points(q), h / np.sqrt(2.0))
    lower = np.count_nonzero(inside & ~uncertain) * h**2
    upper = lower + np.count_nonzero(uncertain) * h**2
    assert lower <= area <= upper
    # The bracket is tight enough to reject double counting of the centre
    # region (the shoelace area counts it twice).
    assert abs(shape._signed_area(pts)) > upper


# ---------------------------------------------------------------------------
# packing ratio and loop count
# ---------------------------------------------------------------------------


def test_packing_ratio_of_triple_covered_circle() -> None:
    rng = np.random.default_rng(4)
    big_r, n = 2.0, 1500
    deployed = ngon_area(n, big_r)
    folded2d = circle(n, big_r / 3.0, turns=3)
    rot = random_rotation(rng)
    folded = lift(folded2d, rot, rng.standard_normal(3))
    folded += 1e-10 * rng.standard_normal(folded.shape)
    ratio = packing_ratio(folded, deployed)
    # Exact polygon ratio: each loop is the regular (n/3)-gon of radius R/3.
    exact = ngon_area(n // 3, big_r / 3.0) / deployed
    assert abs(ratio - exact) <= (snap_bound(folded2d) + 1e-8) / deployed
    # Against 1/9: relative polygonisation error of the (n/3)-gon is at most
    # 2 pi^2 / (3 (n/3)^2) ~ 3e-5.
    assert ratio == pytest.approx(1.0 / 9.0, rel=2 * np.pi**2 / (3 * (n / 3) ** 2))
    assert loop_count(folded) == 3
    with pytest.raises(ValueError):
        packing_ratio(folded, 0.0)


def test_loop_count_figure_eight_and_reversed_circle() -> None:
    rng = np.random.default_rng(5)
    rot = random_rotation(rng)
    assert loop_count(lift(gerono(400), rot, np.zeros(3))) == 0
    assert loop_count(lift(circle(100)[::-1], rot, np.zeros(3))) == 1


# ---------------------------------------------------------------------------
# self-contacts
# ---------------------------------------------------------------------------


def test_planar_figure_eight_crossing_is_a_contact() -> None:
    a = 0.5
    pts = np.c_[gerono(1000, a, phase=0.3 * 2 * np.pi / 1000), np.zeros(1000)]
    contacts = find_self_contacts(pts, section_size=0.05)
    assert len(contacts) == 1
    c = contacts[0]
    assert isinstance(c, Contact) and c.i < c.j
    # The strands intersect exactly (planar curve): distance is rounding.
    assert c.distance < 1e-12
    seg = np.max(np.linalg.norm(np.roll(pts, -1, axis=0) - pts, axis=1))
    assert np.linalg.norm(c.point) < seg
    # Tangents at the crossing are (1, +-a): line angle 2 atan(a).  The
    # curvature vanishes at the crossing, so the chords' directions agree
    # with the tangents to O(seg^2); 1e-4 rad is loose.
    assert c.angle == pytest.approx(2.0 * np.arctan(a), abs=1e-4)
    assert self_intersects(pts, 0.05)


def test_stacked_parallel_layers_are_not_contacts() -> None:
    # Doubly covered circle whose two layers stay exactly d apart:
    # r = R + d/2 sin(phi/2), z = d/2 cos(phi/2) over phi in [0, 4 pi).
    section, n, big_r = 0.05, 1000, 1.0
    d = 0.1 * section
    phi = 4.0 * np.pi * np.arange(n) / n
    rad = big_r + 0.5 * d * np.sin(phi / 2)
    pts = np.c_[rad * np.cos(phi), rad * np.sin(phi), 0.5 * d * np.cos(phi / 2)]
    assert find_self_contacts(pts, section) == []
    assert not self_intersects(pts, section)
    assert loop_count(pts) == 2
    # The layers are within the section size; only the angle criterion
    # excludes them (with it disabled they are reported).
    assert len(find_self_contacts(pts, section, max_parallel_angle=0.0)) >= 1


def test_toroidal_helix_with_large_pitch_has_no_contacts() -> None:
    # Closed helix winding q times around a torus tube of radius a: adjacent
    # windings are >= ~0.5 apart, the tube diameter is 0.4.
    big_r, a, q, n = 1.0, 0.2, 8, 1200
    t = 2.0 * np.pi * np.arange(n) / n
    rad = big_r + a * np.cos(q * t)
    pts = np.c_[rad * np.cos(t), rad * np.sin(t), a * np.sin(q * t)]
    assert find_self_contacts(pts, 0.1) == []
    # Sanity: with a section larger than the tube diameter and an arc
    # separation below half a winding (~0.74), the two sides of the windings
    # (~0.4 apart, crossing at ~64 degrees or more) are reported.  The close
    # pairs form continuous bands, merged into few contacts.
    contacts = find_self_contacts(pts, 0.45, min_arc_separation=0.5)
    assert len(contacts) > 0
    assert all(c.distance < 0.45 and c.angle > np.deg2rad(30) for c in contacts)


def test_curve_passing_through_itself_in_3d() -> None:
    rng = np.random.default_rng(6)
    n, a, section = 1000, 0.5, 0.05
    t = 2.0 * np.pi * (np.arange(n) + 0.37) / n
    xy = np.c_[np.sin(t), a * np.sin(t) * np.cos(t)]
    rot, shift = random_rotation(rng), rng.standard_normal(3)
    # z(0) = z(pi) = 0.2: the strands meet at (0, 0, 0.2), crossing at
    # acos(0.39 / 1.61) ~ 76 degrees.
    through = np.c_[xy, 0.3 * np.sin(2 * t) + 0.2 * np.cos(2 * t)] @ rot.T + shift
    contacts = find_self_contacts(through, section)
    assert len(contacts) == 1
    seg = np.max(np.linalg.norm(np.roll(through, -1, axis=0) - through, axis=1))
    expected = rot @ np.array([0.0, 0.0, 0.2]) + shift
    # The polyline's crossing is within one segment length of the smooth one.
    assert np.linalg.norm(contacts[0].point - expected) < seg
    assert contacts[0].distance < seg**2
    assert contacts[0].angle == pytest.approx(np.arccos(0.39 / 1.61), abs=1e-2)
    # Same projection, but z(0) = 0.3 and z(pi) = -0.3: strands 0.6 apart.
    over = np.c_[xy, 0.3 * np.cos(t)] @ rot.T + shift
    assert not self_intersects(over, section)


def test_contact_search_is_independent_of_block_size(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    pts = np.c_[gerono(600, 0.5, phase=0.01), np.zeros(600)]
    ref = find_self_contacts(pts, 0.05)
    monkeypatch.setattr(shape, "_PAIR_BLOCK", 997)
    small = find_self_contacts(pts, 0.05)
    assert ref == small and len(ref) == 1
    np.testing.assert_array_equal(ref[0].point, small[0].point)


def test_contact_is_frozen() -> None:
    c = Contact(i=1, j=5, distance=0.1, angle=0.5, point=[0.0, 1.0, 2.0])
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.i = 3  # type: ignore[misc]
    with pytest.raises(ValueError):
        c.point[0] = 1.0
    assert c.point.shape == (3,)


def test_input_validation() -> None:
    with pytest.raises(ValueError):
        filled_area(np.zeros((5, 3)))
    with pytest.raises(ValueError):
        turning_number([[0.0, np.nan], [1.0, 0.0], [0.0, 1.0]])
    with pytest.raises(ValueError):
        find_self_contacts(np.zeros((10, 3)), section_size=0.0)
    assert filled_area([[0.0, 0.0], [1.0, 1.0]]) == 0.0


def test_planar_rosette_has_three_crossing_contacts() -> None:
    # The trefoil rosette crosses itself at three points related by the
    # curve's 3-fold rotational symmetry.
    n = 900
    t = 2.0 * np.pi * (np.arange(n) + 0.25) / n
    pts = np.c_[np.sin(t) + 2 * np.sin(2 * t), np.cos(t) - 2 * np.cos(2 * t), 0 * t]
    contacts = find_self_contacts(pts, section_size=0.1)
    assert len(contacts) == 3
    radii = [np.linalg.norm(c.point[:2]) for c in contacts]
    # Discrete crossings sit within ~seg^2 * curvature of the smooth ones
    # (seg ~ 0.03); 1e-2 is a loose bound, the crossings are ~1 from the
    # centre and ~1.7 apart.
    assert max(radii) - min(radii) < 1e-2
    assert all(c.distance < 1e-12 for c in contacts)


def test_filled_area_robust_on_random_tangled_polygons() -> None:
    rng = np.random.default_rng(7)
    for _ in range(5):
        pts = rng.uniform(-1.0, 1.0, size=(40, 2))
        area = filled_area(pts)
        hull = shapely.MultiPoint(pts).convex_hull.area
        # Filled region lies inside the convex hull (snapping can move the
        # boundary by ~1e-7, hence the relative slack).
        assert 0.0 < area <= hull * (1.0 + 1e-6)
        # Monte Carlo check with an independent winding-number routine:
        # 4000 uniform samples over the square of area 4; the seeded test is
        # deterministic, the 5-sigma binomial band makes it insensitive to
        # the seed.
        q = rng.uniform(-1.0, 1.0, size=(4000, 2))
        p_hat = np.mean(_winding_by_angles(pts, q) != 0)
        sigma = np.sqrt(max(p_hat * (1.0 - p_hat), 1e-3) / len(q))
        assert abs(p_hat - area / 4.0) < 5.0 * sigma


# --- passages of a moving centreline through itself ---------------------------------------
def _crossing_curve(z: float, n: int = 200) -> np.ndarray:
    """A closed 3D figure-eight whose two strands cross over the origin ``2 z`` apart
    (the strand through t = 0 at height ``z``, the one through t = pi at ``-z``); the
    nodes sit half a step off the crossing."""
    t = 2.0 * np.pi * (np.arange(n) + 0.5) / n
    return np.c_[np.sin(t), 0.5 * np.sin(2.0 * t), z * np.cos(t)]


def test_a_strand_moved_through_another_is_one_passage_where_and_when_they_meet():
    z0, z1 = 0.3, -0.2
    passages = shape.find_passages([_crossing_curve(z0), _crossing_curve(z1)])
    assert len(passages) == 1
    p = passages[0]
    # the heights move linearly, so the strands meet where z(tau) = 0 (up to the chord
    # sag of the half-step-off nodes, which shifts the meeting by O(h^2))
    assert p.frame == 1 and abs(p.fraction - z0 / (z0 - z1)) < 1e-3
    assert np.linalg.norm(p.point) < 1e-2
    assert (p.i, p.j) == (99, 199)  # the segments over t = pi and t = 0


def test_strands_that_come_to_touch_or_move_rigidly_do_not_pass_through_each_other():
    touch = [_crossing_curve(z) for z in (0.3, 0.1, 0.0)]
    assert shape.find_passages(touch) == []
    back = [_crossing_curve(z) for z in (0.3, 0.02, 0.3)]
    assert shape.find_passages(back) == []
    base = _crossing_curve(0.3)
    c, s = np.cos(0.4), np.sin(0.4)
    turned = base @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]).T + [0.5, -0.2, 0.1]
    assert shape.find_passages([base, turned]) == []


def test_passages_are_found_in_small_steps_as_in_one():
    zs = np.linspace(0.3, -0.25, 7)
    many = shape.find_passages([_crossing_curve(z) for z in zs])
    assert len(many) == 1
    k = many[0].frame
    assert zs[k - 1] > 0.0 > zs[k]


def test_passages_reject_frames_of_different_sizes():
    with pytest.raises(ValueError, match="same number of points"):
        shape.find_passages([_crossing_curve(0.1, 100), _crossing_curve(0.1, 120)])
    with pytest.raises(ValueError, match="at least 2"):
        shape.find_passages([_crossing_curve(0.1)], min_index_separation=1)


def test_a_clearance_counts_only_strands_that_clearly_swap_sides():
    # lines 2 z apart: a swing from +0.3 to -0.2 clears 0.1 on both sides, one from
    # +0.04 to -0.04 (strands lying on each other, drifting through) does not
    wide = [_crossing_curve(z) for z in (0.3, -0.2)]
    assert len(shape.find_passages(wide, clearance=0.1)) == 1
    drift = [_crossing_curve(z) for z in (0.04, 0.01, -0.02, -0.04)]
    assert len(shape.find_passages(drift)) == 1
    assert shape.find_passages(drift, clearance=0.1) == []
    with pytest.raises(ValueError, match="clearance"):
        shape.find_passages(wide, clearance=-1.0)


def test_winding_numbers_by_y_ranges_equal_the_all_pairs_count():
    from ringfold.shape import _winding_numbers, _winding_numbers_dense

    rng = np.random.default_rng(11)
    for trial in range(300):
        n = int(rng.integers(2, 80))
        poly = rng.standard_normal((n, 2))
        queries = rng.standard_normal((int(rng.integers(1, 120)), 2))
        if trial % 3 == 0:  # ties: horizontal edges, queries at vertex heights and on vertices
            poly = np.round(poly * 3) / 3
            queries = np.round(np.vstack([queries, poly[: min(n, 7)]]) * 3) / 3
        assert np.array_equal(_winding_numbers(poly, queries), _winding_numbers_dense(poly, queries)), trial
    # a three-times-covered circle
    t = np.linspace(0, 6 * np.pi, 300, endpoint=False)
    circle = np.c_[np.cos(t), np.sin(t)]
    assert list(_winding_numbers(circle, np.array([[0.0, 0.0], [2.0, 0.0], [0.3, -0.2]]))) == [3, 0, 3]


def test_importing_shape_does_not_import_shapely_or_the_pair_search():
    import subprocess
    import sys

    code = ("import sys, ringfold.shape; print('shapely' in sys.modules, 'ringfold.pairs' in sys.modules, "
            "'numba' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
    assert out.stdout.split() == ["False", "False", "False"]


def test_self_contact_candidates_from_the_cell_list_equal_the_all_pairs_scan():
    """The cell-list candidates of find_self_contacts are exactly the all-pairs scan's, in order,
    on random closed curves and on folded rings (three loops stacked)."""
    from ringfold.shape import _contact_candidates, _contact_candidates_dense

    rng = np.random.default_rng(7)
    curves = []
    for trial in range(20):
        n = int(rng.integers(8, 300))
        t = np.linspace(0, 2 * np.pi, n, endpoint=False)
        turns = int(rng.integers(1, 4))
        r = 1 + 0.3 * rng.standard_normal(n).cumsum() / np.sqrt(n)
        curves.append(np.stack([r * np.cos(turns * t), r * np.sin(turns * t), 0.05 * rng.standard_normal(n)], axis=1))
    for pts in curves:
        d = np.roll(pts, -1, axis=0) - pts
        length = np.linalg.norm(d, axis=1)
        unit = d / length[:, None]
        mid = pts + 0.5 * d
        arc = np.cumsum(length) - 0.5 * length
        valid = length > 0
        for sec, cos_max in ((0.05, np.cos(np.pi / 6)), (0.2, None)):
            args = (mid, unit, length, valid, arc, float(length.sum()), sec, 3 * sec + 2 * length.max(), cos_max)
            fast, dense = _contact_candidates(*args), _contact_candidates_dense(*args)
            assert np.array_equal(fast[0], dense[0]) and np.array_equal(fast[1], dense[1])
