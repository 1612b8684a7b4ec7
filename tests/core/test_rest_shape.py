"""The strip's rest shape: exact for flat stress-free rings, helices for constant 3D curvatures."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ringfold import ArcChainRing, CircleRing, PolygonRing
from ringfold.geometry import Segment, SegmentKind
from ringfold.rest_shape import rest_shape

FLAT_RINGS = [PolygonRing(6, -1.8), PolygonRing(5, 1.0), PolygonRing(4, 0.0), CircleRing()]


@pytest.mark.parametrize("ring", FLAT_RINGS, ids=lambda r: r.description)
@pytest.mark.parametrize("start_fraction", [0.0, 0.25, 0.6])
def test_a_stress_free_flat_ring_rests_as_its_closed_shape(ring, start_fraction):
    start = start_fraction * ring.length
    shape = rest_shape(ring, start=start)
    assert shape.s[0] == 0.0 and shape.s[-1] == pytest.approx(ring.length, rel=1e-14)
    np.testing.assert_allclose(shape.points, ring.positions(shape.s + start), atol=1e-12 * ring.R0)
    np.testing.assert_allclose(shape.frames[:, 2], ring.tangents(shape.s + start), atol=1e-12)
    gram = np.einsum("nij,nkj->nik", shape.frames, shape.frames)
    np.testing.assert_allclose(gram, np.broadcast_to(np.eye(3), gram.shape), atol=1e-13)
    assert np.allclose(np.linalg.det(shape.frames), 1.0)  # right-handed: e1 x e2 = e3
    assert shape.closure_gap < 1e-12 * ring.R0


def _one_piece_ring(natural, R=0.2):
    return ArcChainRing(pieces=(Segment(2 * math.pi * R, 1.0 / R, SegmentKind.ARC, natural=natural),), R0=R)


def test_a_naturally_straight_strip_rests_straight():
    ring = _one_piece_ring((0.0, 0.0, 0.0))
    shape = rest_shape(ring)
    assert not ring.stress_free
    assert shape.closure_gap == pytest.approx(ring.length, rel=1e-13)
    direction = shape.points[-1] - shape.points[0]
    offsets = np.cross(shape.points - shape.points[0], direction / np.linalg.norm(direction))
    assert np.abs(offsets).max() < 1e-13 * ring.R0


@pytest.mark.parametrize("natural", [(5.0, 2.0, 0.0), (5.0, 2.0, 3.0), (0.0, 4.0, -2.5)])
def test_constant_natural_curvatures_rest_as_a_helix(natural):
    """Constant body curvatures: a helix about the Darboux vector with curvature sqrt(k1^2 + k2^2)
    and torsion k3, radius kappa / (kappa^2 + tau^2), rising tau / w per unit length along the axis."""
    ring = _one_piece_ring(natural)
    shape = rest_shape(ring, spacing=ring.length / 400)
    k1, k2, k3 = natural
    kappa, tau = math.hypot(k1, k2), k3
    w = math.sqrt(kappa**2 + tau**2)
    axis = shape.frames[0].T @ (np.array(natural) / w)  # the Darboux vector is constant in space too
    np.testing.assert_allclose(shape.frames[-1].T @ (np.array(natural) / w), axis, atol=1e-12)
    rise = (shape.points - shape.points[0]) @ axis
    np.testing.assert_allclose(rise, shape.s * tau / w, atol=1e-12 * ring.R0)
    radial = shape.points - shape.points[0] - rise[:, None] * axis
    distances = np.linalg.norm(np.diff(radial, axis=0), axis=1)
    # chords of a circle of radius r: 2 r sin(w ds / 2) for arc-length steps ds
    ds = np.diff(shape.s)
    r = kappa / w**2
    np.testing.assert_allclose(distances, 2 * r * np.sin(0.5 * w * ds), rtol=1e-9)


def test_natural_curvatures_equal_to_the_assembled_ones_are_the_stress_free_ring():
    R = 0.2
    plain = Segment(1.0, 1.0 / R)
    same = Segment(1.0, 1.0 / R, natural=(1.0 / R, 0.0, 0.0))
    assert same == plain and same.stress_free
    with pytest.raises(ValueError, match=r"\(k1_0, k2_0, k3_0\)"):
        Segment(1.0, 1.0, natural=(1.0, 2.0))
    with pytest.raises(ValueError, match="finite"):
        Segment(1.0, 1.0, natural=(1.0, math.inf, 0.0))


def test_polygon_sides_resting_out_of_plane_make_a_3d_rest_shape_with_stress_free_corners():
    plain = PolygonRing(6, -1.0)
    bent = PolygonRing(6, -1.0, side_rest=(-1.0, 0.8, 0.0))
    assert plain.stress_free and not bent.stress_free
    assert PolygonRing(6, -1.0, side_rest=(-1.0, 0.0, 0.0)) == plain  # the stress-free triple is no rest shape
    assert [seg.natural_curvatures for seg in bent.segments if seg.kind is SegmentKind.CORNER] == \
        [seg.natural_curvatures for seg in plain.segments if seg.kind is SegmentKind.CORNER]
    assert all(seg.natural_curvatures == (-1.0 / 0.2, 0.8 / 0.2, 0.0)
               for seg in bent.segments if seg.kind is SegmentKind.SIDE)
    shape = rest_shape(bent)
    assert np.ptp(shape.points[:, 0]) > 0.01 * bent.R0  # leaves the ring's plane
    per_side = PolygonRing(6, -1.0, side_rest=[(-1.0, 0.8 * (k % 2), 0.0) for k in range(6)])
    assert [seg.natural_curvatures[1] for seg in per_side.segments if seg.kind is SegmentKind.SIDE] == \
        [0.0, 4.0, 0.0, 4.0, 0.0, 4.0]
    with pytest.raises(ValueError, match="one triple"):
        PolygonRing(6, -1.0, side_rest=[(0.0, 0.0, 0.0)] * 5)


@pytest.mark.parametrize("ring", FLAT_RINGS[:3], ids=lambda r: r.description)
def test_discrete_rest_curvatures_of_a_stress_free_ring_are_the_full_ring_models_own(ring):
    """On the full-ring model's mesh, the rest curvatures from the rest shape equal those the
    model takes from the flat, closed ring's edge frames (to round-off)."""
    from ringfold.der import DEROptions
    from ringfold.der.model import DiscreteRingProblem
    from ringfold.rest_shape import discrete_rest_curvatures

    problem = DiscreteRingProblem(ring, 0.77, 12.3, 1e4, DEROptions(nodes=120))
    np.testing.assert_allclose(discrete_rest_curvatures(ring, problem.s_nodes), problem.Kbar, atol=1e-12)


def test_discrete_rest_curvatures_of_strips_straight_and_curved_out_of_plane():
    from ringfold.rest_shape import discrete_rest_curvatures

    R = 0.2
    s_nodes = np.linspace(0.0, 2 * math.pi * R, 101)[:-1]
    straight = _one_piece_ring((0.0, 0.0, 0.0), R)
    assert np.abs(discrete_rest_curvatures(straight, s_nodes)).max() < 1e-13
    k2 = 3.0  # 1/m
    bent = _one_piece_ring((0.0, k2, 0.0), R)
    K = discrete_rest_curvatures(bent, s_nodes)
    ell = s_nodes[1] - s_nodes[0]
    # a chord-frame rod on an arc of curvature k: consecutive chords turn by k * ell about e2
    np.testing.assert_allclose(K[:, 1], 2 * math.sin(0.5 * k2 * ell), rtol=1e-12)
    assert np.abs(K[:, [0, 2]]).max() < 1e-13
