"""Fabrication templates: the deployed ring drawn 1:1, to cut, bend or check a ring against.

Contract: a ring (its chain of arcs and lines) in, files out; nothing is approximated that
the formats can hold exactly. :func:`template_pieces` gives the deployed centreline as
exact arcs and lines in millimetres (the plane of the ring, ``u`` along ``E2`` and ``v``
along ``E3``, the ring's centre at the origin), :func:`write_svg` writes them as SVG arcs
(svgpathtools) and :func:`write_dxf` as a DXF polyline with bulges (ezdxf), both in
millimetres so that a print at 100 % or a laser cutter reproduces the ring's size. Each
template marks the loading points (circles), the joint where the strip's two ends are
joined (a tick across the strip at ``s = L/4``, the point midway between the loading
corners ``A`` and ``B`` where the rod model's mirror plane cuts the ring) and carries a
scale bar of :data:`SCALE_BAR_MM`. Multi-layer (coiled) rings are drawn as their
projection: the centreline runs round as many times as the ring has layers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .files import atomic_path
from .geometry import Ring
from .units import MM

__all__ = ["SCALE_BAR_MM", "TemplatePiece", "template_marks", "template_pieces", "write_dxf", "write_svg"]

#: Length of the scale bar on every template (mm).
SCALE_BAR_MM = 50.0

#: Radius of the circles that mark the loading points (mm).
LOADING_MARK_MM = 2.0

#: Length of the tick across the strip that marks the joint (mm).
JOINT_TICK_MM = 8.0



@dataclass(frozen=True)
class TemplatePiece:
    """One arc or line of the deployed centreline (mm).

    ``start`` and ``end`` are ``u + i v`` (complex, mm); ``curvature`` is in 1/mm (0 for a
    line), positive when turning counterclockwise; ``turning`` the tangent's turn (rad).
    """

    start: complex
    end: complex
    curvature: float
    turning: float

    @property
    def length(self) -> float:
        """Arc length (mm)."""
        return abs(self.turning / self.curvature) if self.curvature else abs(self.end - self.start)

    @property
    def tangent(self) -> complex:
        """Unit tangent at the start (the chord turns half the piece's turning)."""
        chord = self.end - self.start
        return chord / abs(chord) * complex(np.exp(-0.5j * self.turning))

    @property
    def centre(self) -> complex:
        """Centre of an arc (to the left of the tangent for a counterclockwise one; mm)."""
        return self.start + 1j * self.tangent / self.curvature


def _uv(ring: Ring, s) -> np.ndarray:
    """Deployed positions at arc lengths ``s`` (m) as ``u + i v`` in mm (the ring's plane)."""
    p = ring.positions(np.atleast_1d(s))
    return (p[:, 1] + 1j * p[:, 2]) / MM


def template_pieces(ring: Ring) -> tuple[TemplatePiece, ...]:
    """The deployed centreline of ``ring`` as exact arcs and lines, in mm, from corner ``A``
    (zero-length pieces left out; arcs split into pieces of at most a quarter turn, so that
    no piece is a full circle whose ends coincide)."""
    out = []
    s0 = 0.0
    for seg in ring.segments:
        if seg.length > 0.0:
            parts = max(1, math.ceil(abs(seg.turning) / (0.5 * math.pi) - 1e-12))
            uv = _uv(ring, s0 + seg.length * np.arange(parts + 1) / parts)
            for k in range(parts):
                out.append(TemplatePiece(start=complex(uv[k]), end=complex(uv[k + 1]), curvature=seg.curvature * MM,
                                         turning=seg.turning / parts))
        s0 += seg.length
    return tuple(out)


def template_marks(ring: Ring) -> dict:
    """Where the marks go (mm, ``u + i v``): the loading points, the joint and its tick
    direction (a unit normal to the strip there)."""
    s_joint = 0.25 * ring.length
    ds = 1e-6 * ring.length
    before, joint, after = _uv(ring, [s_joint - ds, s_joint, s_joint + ds])
    tangent = after - before
    return {"loading": list(_uv(ring, [lp.s for lp in ring.loading_points])), "joint": complex(joint),
            "joint_normal": complex(1j * tangent / abs(tangent))}


def _extent(pieces, marks) -> tuple[float, float, float, float]:
    pts = [p.start for p in pieces] + [p.end for p in pieces] + list(marks["loading"])
    # arcs can bulge past their end points: include their extreme points on the circle
    for p in pieces:
        if p.curvature:
            centre, r = p.centre, abs(1.0 / p.curvature)
            angle0 = float(np.angle(p.start - centre))
            pts += [centre + r * 1j ** k for k in range(4) if _on_arc(angle0, p.turning, 0.5 * math.pi * k)]
    u = [z.real for z in pts]
    v = [z.imag for z in pts]
    return min(u), max(u), min(v), max(v)


def _on_arc(angle0: float, turning: float, angle: float) -> bool:
    """Whether polar ``angle`` (about the centre) lies on the arc from ``angle0`` swept by
    ``turning``."""
    delta = (angle - angle0) % (2 * math.pi) if turning > 0 else (angle0 - angle) % (2 * math.pi)
    return delta <= abs(turning)


def write_svg(ring: Ring, path: str | Path, *, margin_mm: float = 10.0) -> Path:
    """The template as SVG in mm (svgpathtools): the centreline as exact arcs and lines,
    loading points, the joint tick and a :data:`SCALE_BAR_MM` scale bar. SVG's ``y`` axis
    points down: ``v`` is drawn as ``-y``."""
    import svgpathtools as svg

    pieces, marks = template_pieces(ring), template_marks(ring)
    umin, umax, vmin, vmax = _extent(pieces, marks)

    def pt(z: complex) -> complex:  # (u, v) -> SVG (x, y)
        return complex(z.real, -z.imag)

    segments = []
    for p in pieces:
        if p.curvature:
            r = abs(1.0 / p.curvature)
            # SVG's sweep flag 1 turns clockwise on screen (y down): counterclockwise in (u, v)
            segments.append(svg.Arc(pt(p.start), complex(r, r), 0.0, abs(p.turning) > math.pi, p.turning > 0,
                                    pt(p.end)))
        else:
            segments.append(svg.Line(pt(p.start), pt(p.end)))
    ring_path = svg.Path(*segments)
    bar_y = -(vmin - 0.5 * margin_mm)
    bar = svg.Path(svg.Line(complex(umin, bar_y), complex(umin + SCALE_BAR_MM, bar_y)))
    joint = marks["joint"]
    n = marks["joint_normal"] * 0.5 * JOINT_TICK_MM
    tick = svg.Path(svg.Line(pt(joint - n), pt(joint + n)))
    circles = []
    for z in marks["loading"]:
        c, r = pt(z), LOADING_MARK_MM
        circles.append(svg.Path(svg.Arc(c + r, complex(r, r), 0.0, False, True, c - r),
                                svg.Arc(c - r, complex(r, r), 0.0, False, True, c + r)))
    x0, y0 = umin - margin_mm, -vmax - margin_mm
    width, height = (umax - umin) + 2 * margin_mm, (vmax - vmin) + 2 * margin_mm + margin_mm
    path = Path(path)
    with atomic_path(path) as tmp:
        svg.wsvg([ring_path, bar, tick, *circles], colors="kkr" + "b" * len(circles),
                 stroke_widths=[0.3, 0.5, 0.5] + [0.3] * len(circles),
                 attributes=[{"id": "centreline", "fill": "none"}, {"id": "scale-bar"}, {"id": "joint"}]
                 + [{"id": f"loading-{k}", "fill": "none"} for k in range(len(circles))],
                 filename=str(tmp), dimensions=(f"{width:.6f}mm", f"{height:.6f}mm"),
                 viewbox=f"{x0:.6f} {y0:.6f} {width:.6f} {height:.6f}")
    return path


def write_dxf(ring: Ring, path: str | Path) -> Path:
    """The template as DXF in mm (ezdxf): the centreline as one closed polyline whose
    bulges are the exact arcs (layer ``CENTRELINE``), loading-point circles (``LOADING``),
    the joint tick (``JOINT``) and the scale bar (``SCALE``)."""
    import ezdxf

    pieces, marks = template_pieces(ring), template_marks(ring)
    umin, _, vmin, _ = _extent(pieces, marks)
    doc = ezdxf.new("R2010", units=ezdxf.units.MM)
    msp = doc.modelspace()
    for name, colour in (("CENTRELINE", 7), ("LOADING", 5), ("JOINT", 1), ("SCALE", 7)):
        doc.layers.add(name, color=colour)
    # bulge = tan(turning / 4), positive counterclockwise, on the vertex that starts the arc
    vertices = [(p.start.real, p.start.imag, 0.0, 0.0, math.tan(p.turning / 4.0)) for p in pieces]
    msp.add_lwpolyline(vertices, format="xyseb", close=True, dxfattribs={"layer": "CENTRELINE"})
    for z in marks["loading"]:
        msp.add_circle((z.real, z.imag), LOADING_MARK_MM, dxfattribs={"layer": "LOADING"})
    joint, n = marks["joint"], marks["joint_normal"] * 0.5 * JOINT_TICK_MM
    msp.add_line(((joint - n).real, (joint - n).imag), ((joint + n).real, (joint + n).imag),
                 dxfattribs={"layer": "JOINT"})
    y = vmin - 5.0
    msp.add_line((umin, y), (umin + SCALE_BAR_MM, y), dxfattribs={"layer": "SCALE"})
    msp.add_text(f"{SCALE_BAR_MM:g} mm", dxfattribs={"layer": "SCALE", "height": 3.0}).set_placement(
        (umin, y - 4.0))
    path = Path(path)
    with atomic_path(path) as tmp:
        doc.saveas(tmp)
    return path
