import math

import numpy as np
import pytest
import shapely

from ringfold import CircleRing, CurvatureOutOfRange, PolygonRing, SizeConvention, admissible_curvature_range
from ringfold.geometry import SegmentKind


def test_hexagon_source_range_is_cusp_to_cusp():
    # SPEC 1: about [-2.1, 3] for the hexagon, exactly -2 pi / 3 and 3
    lo, hi = admissible_curvature_range(6, SizeConvention.SOURCE)
    assert lo == pytest.approx(-2 * math.pi / 3, abs=1e-12)
    assert hi == pytest.approx(3.0, abs=1e-12)


@pytest.mark.parametrize("n, expected", [(8, 1 + 1 / math.sin(math.pi / 8)), (4, 1 + math.sqrt(2))])
def test_convex_limits(n, expected):
    # SPEC 1 quotes 3.63 (octagon) and 2.42 (square) rounded; the cusp condition is 1 + 1/sin(pi/n)
    assert admissible_curvature_range(n)[1] == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("size", list(SizeConvention))
@pytest.mark.parametrize("n", [3, 4, 6, 8, 12])
def test_corners_turn_by_pi_at_the_limits(n, size):
    lo, hi = admissible_curvature_range(n, size)
    assert PolygonRing(n, lo, size=size).corner_turning == pytest.approx(math.pi, abs=1e-9)
    # the convex circumradius limit is a tangency (asin near 1): a rounding error eps in c
    # becomes sqrt(eps) ~ 1e-8 in the turning angle
    assert PolygonRing(n, hi, size=size).corner_turning == pytest.approx(-math.pi, abs=1e-7)


def test_source_is_length_concave_and_continuous_at_zero():
    straight = PolygonRing(6, 0.0).side_length
    assert PolygonRing(6, -1.8).side_length == pytest.approx(straight, rel=1e-15)  # SPEC: same side length
    for size in SizeConvention:
        assert PolygonRing(6, 1e-9, size=size).side_length == pytest.approx(straight, rel=1e-8)
        assert PolygonRing(6, -1e-9, size=size).side_length == pytest.approx(straight, rel=1e-8)


@pytest.mark.parametrize("c", [0.3, 1.0, 2.0, 2.9])
def test_circumradius_outermost_point_on_R0(c):
    # with a vanishing corner radius the ring is the sharp polygon: its outermost point is R0
    ring = PolygonRing(6, c, R0=1.0, corner_radius=1e-7, size=SizeConvention.CIRCUMRADIUS)
    _, pts, _ = ring.centreline(spacing=1e-3, max_turning=1e-3)
    r = np.linalg.norm(pts, axis=1)
    assert r.max() == pytest.approx(1.0, abs=2e-6)


def test_convex_hexagon_at_c_one_is_the_circle():
    ring = PolygonRing(6, 1.0, size=SizeConvention.CIRCUMRADIUS)
    assert ring.corner_turning == pytest.approx(0.0, abs=1e-12)
    assert ring.area == pytest.approx(math.pi * ring.R0**2, rel=1e-12)


@pytest.mark.parametrize("n, c", [(6, -1.8), (6, 0.0), (6, 2.5), (8, -2.87), (3, 1.0), (5, -0.5)])
def test_area_and_length_against_dense_polygon(n, c):
    ring = PolygonRing(n, c)
    s, pts, kappa = ring.centreline(spacing=ring.R0 / 4000, max_turning=1e-3)
    poly = shapely.Polygon(pts[:, 1:])
    assert poly.is_valid
    # inscribed polygon: area error ~ L h^2 kappa / 12, far below 1e-5 here
    assert ring.area == pytest.approx(poly.area, rel=1e-5)
    assert ring.length == pytest.approx(n * (ring.side_length + ring.corner_radius * abs(ring.corner_turning)), rel=1e-14)
    # natural curvature: sides c/R0, corners +-1/rc
    assert set(np.round(np.unique(kappa) * ring.R0, 9)) <= {round(c, 9), round(40.0, 9), round(-40.0, 9)}


def test_deployed_ring_is_centred_and_loading_corner_on_E3():
    ring = PolygonRing(6, -1.0)
    _, pts, _ = ring.centreline(spacing=ring.R0 / 2000)
    assert pts[:, 0] == pytest.approx(0.0)
    centroid = shapely.Polygon(pts[:, 1:]).centroid
    assert abs(centroid.x) < 1e-9 and abs(centroid.y) < 1e-9
    assert ring.loading_point[1] == pytest.approx(0.0, abs=1e-12)
    assert ring.loading_point[2] > 0
    assert ring.symmetric_point[2] == pytest.approx(0.0, abs=1e-12)


def test_quarter_layout_hexagon_and_octagon():
    hexa = PolygonRing(6, 0.0).quarter_segments()
    assert [s.kind for s in hexa] == [SegmentKind.SIDE, SegmentKind.CORNER, SegmentKind.SIDE, SegmentKind.CORNER]
    octa = PolygonRing(8, 0.0).quarter_segments()
    assert len(octa) == 5 and octa[0].kind is SegmentKind.CORNER  # SPEC 3: m = 4 and m = 5
    ring = PolygonRing(8, 0.0)
    assert sum(s.length for s in octa) == pytest.approx(ring.length / 4, rel=1e-14)


def test_circle():
    ring = CircleRing(R0=0.3)
    assert ring.area == pytest.approx(math.pi * 0.09, rel=1e-14)
    assert ring.length == pytest.approx(2 * math.pi * 0.3, rel=1e-14)
    assert np.allclose(ring.natural_curvature([0.0, 1.0]), 1 / 0.3)


def test_natural_curvature_jumps_at_joints():
    ring = PolygonRing(6, -1.0)
    half_corner = ring.segments[0].length
    k = ring.natural_curvature([0.0, half_corner, half_corner + 1e-9, ring.length - 1e-9])
    assert k[0] == pytest.approx(1 / ring.corner_radius)
    assert k[1] == pytest.approx(-1.0 / ring.R0)  # a sample at a joint belongs to the next piece
    assert k[3] == pytest.approx(1 / ring.corner_radius)


@pytest.mark.parametrize("kwargs, pattern", [
    ({"sides": 6, "curvature": -2.3}, r"-2\.3 is outside \[-2\.0943, 3\.0000\] for a 6-gon"),
    ({"sides": 6, "curvature": 3.2}, r"outside"),
    ({"sides": 2}, r"integer >= 3"),
    ({"sides": 6.0}, r"integer >= 3"),
    ({"sides": 6, "R0": 0.0}, r"R0 0.0 m is outside the allowed range \[1e-09, 1e\+06\] m"),
    ({"sides": 6, "corner_radius": -1e-3}, r"corner_radius"),
    ({"sides": 6, "corner_radius": 1.0}, r"\(0, R0"),
])
def test_bad_polygons(kwargs, pattern):
    with pytest.raises(ValueError, match=pattern):
        PolygonRing(**kwargs)


def test_out_of_range_is_its_own_error_type():
    with pytest.raises(CurvatureOutOfRange):
        PolygonRing(8, 4.0)


def test_odd_polygon_has_no_quarter():
    with pytest.raises(ValueError, match="even number of sides"):
        PolygonRing(5, 0.0).quarter_segments()


def test_unknown_size_convention():
    with pytest.raises(ValueError, match="is not a valid SizeConvention"):
        PolygonRing(6, 0.0, size="diameter")
