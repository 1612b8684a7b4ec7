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
