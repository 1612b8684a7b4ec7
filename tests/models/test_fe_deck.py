"""Finite-element decks without a solver: mesh, section, material, boundary conditions, load.

These tests read the deck text back and check it against the specifications; they run in
milliseconds and do not need CalculiX.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ringfold import CircleRing, Loading, Material, PolygonRing, Section, Stiffness
from ringfold.fe import FEOptions, ModelPart, beam_mesh, fold_deck, twist_test_deck
from ringfold.units import MM


def _blocks(text: str) -> dict[str, list[list[str]]]:
    """Keyword line (upper case, as written) -> its data lines split at commas, in order."""
    out: dict[str, list[list[str]]] = {}
    key = None
    for line in text.splitlines():
        if line.startswith("**") or not line.strip():
            continue
        if line.startswith("*"):
            key = line.strip().upper()
            out.setdefault(key, [])
            continue
        out[key].append([c.strip() for c in line.split(",")])
    return out


def _block(blocks, prefix):
    keys = [k for k in blocks if k.startswith(prefix)]
    assert len(keys) == 1, (prefix, list(blocks))
    return blocks[keys[0]]


def _expected_elements(ring: PolygonRing, options: FEOptions, part: ModelPart) -> int:
    """Elements by counting the pieces of the chain the part covers, independently of the mesher."""
    n = ring.sides
    side = math.ceil(ring.side_length / options.element_size - 1e-9)
    half_side = math.ceil(0.5 * ring.side_length / options.element_size - 1e-9)
    corner = options.corner_elements
    half_corner = math.ceil(corner / 2 - 1e-9)
    # the quarter of a hexagon: half side (S is mid-side), corner, side, half corner (A)
    assert n == 6
    quarter = half_side + corner + side + half_corner
    return {ModelPart.QUARTER: quarter, ModelPart.HALF: 2 * quarter, ModelPart.FULL: 4 * quarter}[part]


@pytest.mark.parametrize("part", list(ModelPart))
@pytest.mark.parametrize("curvature", [0.0, -1.8])
def test_mesh_counts_and_nodes_on_the_ring(part, curvature):
    ring = PolygonRing(6, curvature)
    options = FEOptions(element_size=5e-3, corner_elements=6, part=part)
    mesh = beam_mesh(ring, options)
    assert mesh.element_count == _expected_elements(ring, options, part)
    closed = part is ModelPart.FULL
    assert mesh.node_count == 2 * mesh.element_count + (0 if closed else 1)
    # nodes are the ring's own deployed points, in the ring's plane, at increasing s
    assert np.allclose(mesh.points, ring.positions(mesh.s), atol=1e-12)
    assert np.all(np.diff(mesh.s) > 0)
    assert mesh.length == pytest.approx(part.fraction * ring.length, rel=1e-12)
    # middle nodes halve their element in arc length (on the arc, not on the chord)
    e = mesh.elements
    s = np.append(mesh.s, ring.length)  # the closing element of the full ring ends at s = L
    s_end = np.where(e[:, 2] == 0, ring.length, s[e[:, 2]]) if closed else s[e[:, 2]]
    assert np.allclose(s[e[:, 1]] - s[e[:, 0]], s_end - s[e[:, 1]], rtol=1e-9)
    # every element end of one element is the start of the next (a chain), no element longer than asked
    assert np.all(e[1:, 0] == e[:-1, 2])
    assert np.max(s_end - s[e[:, 0]]) <= options.element_size * (1 + 1e-9)


@pytest.mark.parametrize("curvature, turning, per_corner", [(0.0, 60.0, 6), (-1.8, 163.1, 17), (0.5, 31.0, 6),
                                                            (-1.0, 117.3, 12), (2.0, -60.0, 6)])
def test_default_corner_elements_follow_the_turning(curvature, turning, per_corner):
    ring = PolygonRing(6, curvature)
    # one element per 10 deg of the corner's turning, at least 6
    assert math.degrees(ring.corner_turning) == pytest.approx(turning, abs=0.05)
    auto = beam_mesh(ring, FEOptions(element_size=20e-3))
    explicit = beam_mesh(ring, FEOptions(element_size=20e-3, corner_elements=per_corner))
    assert np.array_equal(auto.s, explicit.s)
    on_corners = np.isin(auto.segment[auto.elements[:, 1]],
                         [i for i, seg in enumerate(ring.segments) if seg.kind.value == "corner"])
    # the half ring holds two full corners and two half corners
    assert on_corners.sum() == 2 * per_corner + 2 * math.ceil(per_corner / 2)


def test_loading_and_symmetric_points_are_nodes():
    ring = PolygonRing(6, -1.8)
    L = ring.length
    for part in ModelPart:
        mesh = beam_mesh(ring, FEOptions(part=part))
        A = mesh.loaded[0]
        assert mesh.s[A] % L == pytest.approx(0.0, abs=1e-12) or mesh.s[A] == pytest.approx(L, rel=1e-12)
        assert np.allclose(mesh.points[A], ring.loading_point, atol=1e-12)
        assert mesh.s[mesh.symmetric] == pytest.approx(0.75 * L, rel=1e-12)
        assert np.allclose(mesh.points[mesh.symmetric], ring.symmetric_point, atol=1e-12)
        if part is not ModelPart.QUARTER:
            B = mesh.loaded[1]
            assert mesh.s[B] == pytest.approx(0.5 * L, rel=1e-12)
            # B is A mirrored through the ring's centre plane z = 0 (on the mirror plane y = 0)
            assert np.allclose(mesh.points[B], ring.loading_point * [1, 1, -1], atol=1e-12)


def _numbers(rows):
    return [[float(c) for c in row if c] for row in rows]


@pytest.mark.parametrize("part", list(ModelPart))
def test_deck_content(part):
    ring = PolygonRing(6, 0.0)
    section = Section(thickness=0.5e-3, height=2e-3)
    material = Material(200e9, 0.3)
    options = FEOptions(element_size=10e-3, corner_elements=4, part=part, step_time=50.0, increments=100)
    deck = fold_deck(ring, section, material, Loading(), options, poisson_ratio=0.452)
    b = _blocks(deck.text)
    nodes = np.array(_numbers(_block(b, "*NODE,")))
    assert len(nodes) == deck.mesh.node_count
    assert np.array_equal(nodes[:, 0], np.arange(1, deck.mesh.node_count + 1))
    assert np.allclose(nodes[:, 1:] * MM, deck.mesh.points, atol=1e-12)   # deck in mm
    assert "TYPE=B32R" in next(k for k in b if k.startswith("*ELEMENT"))
    elements = np.array(_numbers(_block(b, "*ELEMENT")), dtype=int)
    assert len(elements) == deck.mesh.element_count
    assert np.array_equal(elements[:, 1:] - 1, deck.mesh.elements)
    # rectangular section: h = 2 mm along local 1 = E1, t = 0.5 mm along local 2
    assert "SECTION=RECT" in next(k for k in b if k.startswith("*BEAM SECTION"))
    assert _numbers(_block(b, "*BEAM SECTION")) == [[2.0, 0.5], [1.0, 0.0, 0.0]]
    # material in MPa with the calibrated Poisson ratio, density of steel in t/mm^3
    assert _numbers(b["*ELASTIC"]) == [[200000.0, 0.452]]
    assert _numbers(b["*DENSITY"]) == [[pytest.approx(7.85e-9, rel=1e-12)]]
    # the bending angle ramps linearly from 0 to theta_end over the step
    assert _numbers(b["*AMPLITUDE, NAME=THETA"]) == [[0.0, 0.0, 50.0, 1.0]]
    dyn = _numbers(_block(b, "*DYNAMIC"))[0]
    assert dyn[1] == 50.0 and dyn[3] == pytest.approx(50.0 / 100)  # step time, largest increment
    assert "NLGEOM" in next(k for k in b if k.startswith("*STEP"))
    loads = {(r[0], int(r[1])): float(r[3]) for r in b["*BOUNDARY, AMPLITUDE=THETA"]}
    fixed = {(r[0], d) for r in b["*BOUNDARY"] for d in range(int(r[1]), int(r[2]) + 1)}
    sets = {k.split("NSET=")[1]: int(v[0][0]) for k, v in b.items() if k.startswith("*NSET")}
    assert sets["NA"] == deck.mesh.loaded[0] + 1
    if part is ModelPart.QUARTER:
        # S on the plane z = 0: u_x (rigid translation), u_z, rotations about x and y; A on y = 0
        assert fixed == {("NS", 1), ("NS", 3), ("NS", 4), ("NS", 5), ("NA", 2), ("NA", 4), ("NA", 6)}
        assert loads == {("NA", 5): pytest.approx(math.pi)}
    else:
        assert sets["NB"] == deck.mesh.loaded[1] + 1
        ab = {("NA", 1), ("NA", 2), ("NA", 3), ("NA", 4), ("NA", 6), ("NB", 4), ("NB", 6)}
        assert fixed == (ab | {("NB", 2)} if part is ModelPart.HALF else ab)
        # the two corners turn the same way about their own, antiparallel tangents (SPEC 7)
        assert loads == {("NA", 5): pytest.approx(math.pi), ("NB", 5): pytest.approx(-math.pi)}
    # output at every increment: strain and kinetic energy totals, displacements
    assert ["ELSE", "ELKE"] in _block(b, "*EL PRINT")
    assert "FREQUENCY=1" in next(k for k in b if k.startswith("*EL PRINT"))
    assert _block(b, "*NODE OUTPUT") == [["U"]]
    assert "units: mm, N, s, MPa" in deck.text and "true nu = 0.3" in deck.text


def test_deck_scales_with_units_and_loading():
    ring = PolygonRing(6, 0.0, R0=0.4, corner_radius=10e-3)
    deck = fold_deck(ring, Section(1e-3, 4e-3), Material(70e9, 0.33), Loading(theta_end=1.0),
                     FEOptions(element_size=20e-3, corner_elements=2))
    b = _blocks(deck.text)
    assert _numbers(b["*ELASTIC"]) == [[70000.0, 0.33]]  # no calibration asked: the true ratio
    assert _numbers(_block(b, "*BEAM SECTION"))[0] == [4.0, 1.0]
    assert float(b["*BOUNDARY, AMPLITUDE=THETA"][0][3]) == 1.0
    z_A = float(_block(b, "*NODE,")[deck.mesh.loaded[0]][3])
    assert z_A * MM == pytest.approx(ring.loading_point[2], rel=1e-12)


def test_circle_deck_and_mesh():
    ring = CircleRing()
    mesh = beam_mesh(ring, FEOptions(element_size=10e-3))
    # half circle of radius 0.2 m, split at S into two quarters of pi R0 / 2 / 10 mm elements
    # (rounded up), all nodes on the circle about the origin
    assert mesh.element_count == 2 * math.ceil(0.5 * math.pi * 0.2 / 10e-3)
    assert np.allclose(np.linalg.norm(mesh.points - [0, 0, 0], axis=1), 0.2, rtol=1e-12)


def test_twist_test_deck():
    text = twist_test_deck(Section(), Material(), 2.5e-3, (8, 16), poisson_ratio=0.45, twist=1e-3)
    b = _blocks(text)
    nodes = _numbers(_block(b, "*NODE,"))
    assert len(nodes) == (2 * 8 + 1) + (2 * 16 + 1)
    lengths = [max(z for _, _, _, z in group) for group in (nodes[:17], nodes[17:])]
    assert lengths == [pytest.approx(20.0), pytest.approx(40.0)]  # 8 and 16 elements of 2.5 mm
    assert [len(b[f"*ELEMENT, TYPE=B32R, ELSET=ETWIST{k}"]) for k in (1, 2)] == [8, 16]
    assert _numbers(b["*ELASTIC"]) == [[200000.0, 0.45]]
    assert "*STATIC" in b and not any("NLGEOM" in k for k in b)  # linear: a small twist
    twists = [float(r[3]) for r in b["*BOUNDARY"] if len(r) == 4]
    assert twists == [1e-3, 1e-3]


@pytest.mark.parametrize("kwargs, match", [
    ({"element_size": 0.0}, "element_size"),
    ({"element_size": -1e-3}, "element_size"),
    ({"corner_elements": 0}, "corner_elements"),
    ({"hht_alpha": -0.5}, r"hht_alpha .* \[-1/3, 0\]"),
    ({"increments": 2000, "initial_increments": 1000}, "initial_increments"),
    ({"part": "eighth"}, "eighth"),
])
def test_bad_options(kwargs, match):
    with pytest.raises(ValueError, match=match):
        FEOptions(**kwargs)


def test_bad_rings():
    with pytest.raises(ValueError, match=r"n = 5: odd"):
        beam_mesh(PolygonRing(5, 0.0))
    assert beam_mesh(PolygonRing(5, 0.0), FEOptions(part="full")).loaded[1] > 0  # full ring: no symmetry needed
    with pytest.raises(ValueError, match="Poisson|poisson"):
        fold_deck(PolygonRing(6, 0.0), poisson_ratio=0.5)


def test_stiffness_reference_of_the_calibration():
    # the number the twist test is calibrated against: SPEC 3's GJ of the default specimen
    GJ = Stiffness(Section(), Material()).GJ
    assert GJ == pytest.approx(200e9 / 2.6 * 0.8424 * 2e-3 * 0.5e-3**3 / 3, rel=1e-4)
