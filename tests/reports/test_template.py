"""Fabrication templates: read back by the libraries that wrote them, the drawn ring has the
ring's length and area, and the scale bar is exact."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from click.testing import CliRunner

from ringfold import CircleRing, PolygonRing
from ringfold.cli import main
from ringfold.geometry import CoiledPolygonRing
from ringfold.plotting.template import write_template_pdf
from ringfold.template import SCALE_BAR_MM, write_dxf, write_svg

RINGS = [PolygonRing(6, -1.8), PolygonRing(4, 2.0), PolygonRing(8, 0.0), CircleRing(), CoiledPolygonRing(4, 2, -1.0)]
IDS = ["hexagon-concave", "square-convex", "octagon-straight", "circle", "double-square"]


def _shoelace_and_segments(points: list[complex], segment_areas: list[float]) -> float:
    z = np.array(points)
    return 0.5 * float(np.sum(z.real * np.roll(z.imag, -1) - np.roll(z.real, -1) * z.imag)) + sum(segment_areas)


@pytest.mark.parametrize("ring", RINGS, ids=IDS)
def test_svg_read_back_has_the_rings_length_and_area(ring, tmp_path):
    import svgpathtools as svg

    paths, attributes = svg.svg2paths(str(write_svg(ring, tmp_path / "t.svg")))
    by_id = {a.get("id"): p for p, a in zip(paths, attributes)}
    centreline = by_id["centreline"]
    assert centreline.isclosed()
    length = sum(seg.length(error=1e-12) for seg in centreline)
    # SVG's y points down: the area of (x, -y) with arcs' circular segments, from the read-back
    # radius and sweep of every arc (an arc's segment lies on its bulging side)
    points, segments = [], []
    for seg in centreline:
        points.append(complex(seg.start.real, -seg.start.imag))
        if isinstance(seg, svg.Arc):
            delta = math.radians(seg.delta)  # signed, clockwise on screen when positive
            r = seg.radius.real
            segments.append(0.5 * r * r * (abs(delta) - math.sin(abs(delta))) * (1.0 if delta > 0 else -1.0))
    area = abs(_shoelace_and_segments(points, segments))
    assert length == pytest.approx(ring.length * 1e3, rel=1e-6)
    # a coiled ring's projection runs round once per layer: its signed area counts each
    assert area == pytest.approx(ring.layers * ring.area * 1e6, rel=1e-6)
    bar = by_id["scale-bar"]
    assert abs(bar.length() - SCALE_BAR_MM) < 1e-9


def test_svg_is_drawn_in_millimetres(tmp_path):
    text = write_svg(PolygonRing(6, -1.8), tmp_path / "t.svg").read_text()
    width = float(re.search(r'width="([0-9.]+)mm"', text).group(1))
    height = float(re.search(r'height="([0-9.]+)mm"', text).group(1))
    box = [float(x) for x in re.search(r'viewBox="([^"]+)"', text).group(1).split()]
    # one user unit is one millimetre of the printed page
    assert box[2] == pytest.approx(width, abs=1e-6) and box[3] == pytest.approx(height, abs=1e-6)


def _bulge_polyline(points, bulges):
    """Length and area of a closed polyline with bulges (DXF arcs): included angle 4 atan(b)."""
    n = len(points)
    length, segments = 0.0, []
    for k in range(n):
        a, b = points[k], points[(k + 1) % n]
        chord = abs(b - a)
        angle = 4.0 * math.atan(bulges[k])
        if abs(angle) < 1e-15:
            length += chord
            continue
        r = chord / (2.0 * math.sin(abs(angle) / 2.0))
        length += r * abs(angle)
        segments.append(0.5 * r * r * (abs(angle) - math.sin(abs(angle))) * (1.0 if angle > 0 else -1.0))
    return length, abs(_shoelace_and_segments(list(points), segments))


@pytest.mark.parametrize("ring", RINGS, ids=IDS)
def test_dxf_read_back_has_the_rings_length_and_area(ring, tmp_path):
    import ezdxf

    doc = ezdxf.readfile(write_dxf(ring, tmp_path / "t.dxf"))
    assert doc.units == ezdxf.units.MM
    msp = doc.modelspace()
    (poly,) = [e for e in msp if e.dxftype() == "LWPOLYLINE" and e.dxf.layer == "CENTRELINE"]
    assert poly.closed
    pts = [(complex(x, y), b) for x, y, _, _, b in poly.get_points("xyseb")]
    length, area = _bulge_polyline([p for p, _ in pts], [b for _, b in pts])
    assert length == pytest.approx(ring.length * 1e3, rel=1e-6)
    assert area == pytest.approx(ring.layers * ring.area * 1e6, rel=1e-6)
    (bar,) = [e for e in msp if e.dxftype() == "LINE" and e.dxf.layer == "SCALE"]
    assert abs(abs(complex(bar.dxf.end.x, bar.dxf.end.y) - complex(bar.dxf.start.x, bar.dxf.start.y))
               - SCALE_BAR_MM) < 1e-9
    assert len([e for e in msp if e.dxftype() == "CIRCLE" and e.dxf.layer == "LOADING"]) == len(ring.loading_points)


def test_pdf_page_is_the_ring_at_full_size(tmp_path):
    ring = PolygonRing(6, -1.8)
    data = write_template_pdf(ring, tmp_path / "t.pdf", margin_mm=10.0).read_bytes()
    box = [float(x) for x in re.search(rb"/MediaBox \[ *([0-9. ]+)\]", data).group(1).split()]
    width_mm, height_mm = (box[2] - box[0]) / 72.0 * 25.4, (box[3] - box[1]) / 72.0 * 25.4
    # the hexagon c = -1.8 spans its corner-to-corner extent; page = extent + margins
    _, pts, _ = ring.centreline(spacing=1e-4)
    u, v = pts[:, 1] * 1e3, pts[:, 2] * 1e3
    assert width_mm == pytest.approx(np.ptp(u) + 20.0, abs=0.05)
    assert height_mm == pytest.approx(np.ptp(v) + 30.0, abs=0.05)


def test_template_command_writes_the_formats_asked_for(tmp_path):
    res = CliRunner().invoke(main, ["template", "--circle", "--format", "svg", "--format", "dxf",
                                    "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["template.dxf", "template.svg"]
    assert f"centreline {CircleRing().length * 1e3:.3f} mm" in res.output
    bad = CliRunner().invoke(main, ["template", "--format", "png", "--out", str(tmp_path)])
    assert bad.exit_code == 2 and "svg" in bad.output


# --- the bend table ------------------------------------------------------------------------

def _rebuilt(table):
    from ringfold.template import polyline_from_steps

    v = table.vertices_mm
    d0 = (v[1] - v[0]) / np.linalg.norm(v[1] - v[0])
    d1 = (v[2] - v[1]) / np.linalg.norm(v[2] - v[1])
    axis = np.cross(d0, d1)
    return polyline_from_steps(table.feed_mm, table.rotation_deg, table.bend_deg, table.final_feed_mm, v[0], d0,
                               axis / np.linalg.norm(axis))


@pytest.mark.parametrize("ring", RINGS[:4], ids=IDS[:4])
def test_the_bend_table_of_a_flat_ring_bends_in_one_plane_and_turns_once_round(ring):
    """Replaying the steps rebuilds the polyline (1e-9 mm); a flat ring's bends all lie in its
    plane (rotations 0 or 180 degrees, bend axes along the strip's height), and the signed bends
    with the closing angle at the joint add up to one full turn."""
    from ringfold.template import bend_table

    table = bend_table(ring, 4.0)
    assert np.abs(_rebuilt(table) - table.vertices_mm).max() < 1e-9
    rotations = np.abs(table.rotation_deg)
    assert np.all((rotations < 1e-9) | (np.abs(rotations - 180.0) < 1e-9))
    assert np.all((table.strip_angle_deg < 1e-6) | (np.abs(table.strip_angle_deg - 180.0) < 1e-6))
    sense = np.where(np.abs(np.cumsum(table.rotation_deg) % 360.0 - 180.0) < 1e-6, -1.0, 1.0)
    assert abs(float(np.sum(sense * table.bend_deg)) + table.closing_deg) == pytest.approx(360.0, abs=1e-9)
    assert float(np.sum(table.feed_mm)) + table.final_feed_mm <= ring.length * 1e3  # chords are shorter
    assert float(np.sum(table.feed_mm)) + table.final_feed_mm == pytest.approx(ring.length * 1e3, rel=1e-3)


def test_the_bend_table_of_a_helical_strip_converges_to_its_curvature_and_torsion():
    """A piece with constant natural curvatures (k1, k2, k3) rests as a helix of curvature
    hypot(k1, k2) and torsion k3: bend per feed and rotation per feed tend to them at second
    order in the step."""
    from ringfold import ArcChainRing
    from ringfold.geometry import Segment, SegmentKind
    from ringfold.template import bend_table

    R = 0.2
    natural = (4.0, 3.0, 2.0)  # 1/m
    ring = ArcChainRing(pieces=(Segment(2 * math.pi * R, 1 / R, SegmentKind.ARC, natural=natural),), R0=R)
    errors = []
    for step in (8.0, 4.0, 2.0):
        table = bend_table(ring, step)
        assert np.abs(_rebuilt(table) - table.vertices_mm).max() < 1e-9
        chords = np.append(table.feed_mm, table.final_feed_mm) * 1e-3  # m
        kappa = np.radians(table.bend_deg) / chords[:-1]  # bend i between chords i and i + 1
        tau = np.radians(table.rotation_deg[1:]) / chords[1:-1]  # from bend plane i - 1 to i, about chord i
        # the strip starts at the joint, which cuts the piece in two with slightly different
        # steps: the few vertices next to a change of step are left out
        even = np.abs(np.diff(chords)) < 1e-9 * chords[1:]
        even_tau = even[:-1] & even[1:]
        errors.append(max(np.abs(kappa[even] / math.hypot(4.0, 3.0) - 1).max(),
                          np.abs(tau[even_tau] / 2.0 - 1).max()))
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert errors[-1] < 1e-4 and np.all(rates > 1.9), (errors, rates)


def test_the_bend_table_csv_and_command(tmp_path):
    import csv

    from ringfold.template import bend_table

    ring = PolygonRing(6, -1.8)
    result = CliRunner().invoke(main, ["template", "--polygon", "6", "--curvature", "-1.8", "--format", "bends",
                                       "--bend-step", "4", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    lines = (tmp_path / "bends.csv").read_text().splitlines()
    assert lines[0].startswith("#") and "degrees" in lines[0]
    rows = list(csv.DictReader(lines[1:]))
    table = bend_table(ring, 4.0)
    assert len(rows) == len(table.feed_mm) + 1
    np.testing.assert_allclose([float(r["bend_deg"]) for r in rows[:-1]], table.bend_deg, atol=1e-6)
    assert float(rows[-1]["feed_mm"]) == pytest.approx(table.final_feed_mm, abs=1e-6)
    bad = CliRunner().invoke(main, ["template", "--polygon", "6", "--format", "bends", "--bend-step", "-1",
                                    "--out", str(tmp_path / "bad")])
    assert bad.exit_code == 2 and "bend step" in bad.output
