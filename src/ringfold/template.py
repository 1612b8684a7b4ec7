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

For a wire or strip bender, :func:`bend_table` turns the strip's rest shape
(:mod:`ringfold.rest_shape`, which is three-dimensional when the pieces are curved out of
plane or twisted) into the length-rotation-angle steps such machines take, from the joint
round to the joint: feed a straight length, rotate the strip about its axis, bend.
:func:`write_bend_table` writes them as CSV.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .files import atomic_path
from .geometry import Ring
from .units import MM

__all__ = ["SCALE_BAR_MM", "BendTable", "TemplatePiece", "bend_table", "template_marks", "template_pieces",
           "write_bend_table", "write_dxf", "write_svg"]

#: Length of the scale bar on every template (mm).
SCALE_BAR_MM = 50.0

#: Radius of the circles that mark the loading points (mm).
LOADING_MARK_MM = 2.0

#: Length of the tick across the strip that marks the joint (mm).
JOINT_TICK_MM = 8.0

#: Where the strip's two ends are joined, as a fraction of the ring's length from corner ``A``.
JOINT_FRACTION = 0.25

#: Default feed between two bends of the bend table (mm).
BEND_STEP_MM = 5.0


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
    s_joint = JOINT_FRACTION * ring.length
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


@dataclass(frozen=True)
class BendTable:
    """The rest shape as bender steps: feed ``feed_mm[i]``, rotate ``rotation_deg[i]``, bend ``bend_deg[i]``.

    The strip runs from the joint (at :data:`JOINT_FRACTION` of the length from corner
    ``A``) once round; its centreline is the polyline through equally spaced points of the
    rest shape (every joint of the chain among them), so it converges to the rest shape at
    second order in the step. Bend ``i`` happens at vertex ``i + 1`` of that polyline, after
    feeding the chord before it; the strip then feeds ``final_feed_mm`` to its end.

    Attributes
    ----------
    feed_mm : (n,) ndarray
        Straight length fed before each bend (mm).
    rotation_deg : (n,) ndarray
        Rotation of the strip about its axis before each bend, from the previous bend's
        plane to this one's (degrees, right-handed about the feed direction; the first is 0).
    bend_deg : (n,) ndarray
        Bend angle (degrees, >= 0): the turn of the feed direction at the vertex.
    strip_angle_deg : (n,) ndarray
        Angle of the bend axis to the strip's height director ``e1`` (degrees): 0 or 180 is
        a bend across the thickness ``t`` (the easy way, as in a flat ring), 90 across the
        height.
    final_feed_mm : float
        Straight length after the last bend (mm).
    vertices_mm : (n + 2, 3) ndarray
        The polyline (mm) the steps make, in the frame of the deployed ring.
    closing_deg : float
        Angle between the last chord and the first, at the joint (degrees; the strip's
        ends meet there at this angle when the rest shape closes).
    """

    feed_mm: np.ndarray
    rotation_deg: np.ndarray
    bend_deg: np.ndarray
    strip_angle_deg: np.ndarray
    final_feed_mm: float
    vertices_mm: np.ndarray
    closing_deg: float


def _signed_angle(a: np.ndarray, b: np.ndarray, axis: np.ndarray) -> float:
    """Angle from unit vector ``a`` to ``b`` about ``axis`` (rad, right-handed)."""
    return math.atan2(float(np.cross(a, b) @ axis), float(a @ b))


def bend_table(ring: Ring, step_mm: float = BEND_STEP_MM, max_bend_deg: float = 15.0) -> BendTable:
    """The bender steps that make ``ring``'s strip in its rest shape.

    Every piece is fed in equal steps of at most ``step_mm`` mm, each bending (and twisting)
    it by at most ``max_bend_deg`` degrees, so tight corners get several small bends.
    """
    from .rest_shape import rest_shape

    if not (isinstance(step_mm, (int, float)) and math.isfinite(step_mm) and step_mm > 0):
        raise ValueError(f"the bend step must be a positive length in mm, got {step_mm!r}")
    if step_mm * MM > 0.25 * ring.length:
        raise ValueError(f"the bend step {step_mm:g} mm is more than a quarter of the ring's length "
                         f"({ring.length / MM:.1f} mm); allowed: up to {0.25 * ring.length / MM:.1f} mm")
    shape = rest_shape(ring, step_mm * MM, start=JOINT_FRACTION * ring.length, max_turning=math.radians(max_bend_deg))
    vertices = shape.points / MM
    chords = np.diff(vertices, axis=0)
    lengths = np.linalg.norm(chords, axis=1)
    keep = lengths > 1e-12 * ring.length / MM
    vertices = np.vstack([vertices[:1], vertices[1:][keep]])
    frames = np.concatenate([shape.frames[:1], shape.frames[1:][keep]])
    chords, lengths = chords[keep], lengths[keep]
    d = chords / lengths[:, None]
    bends, rotations, strip = [], [], []
    plane = None
    for i in range(1, len(d)):
        axis = np.cross(d[i - 1], d[i])
        size = float(np.linalg.norm(axis))
        bends.append(math.atan2(size, float(d[i - 1] @ d[i])))
        if size < 1e-12:
            rotations.append(0.0)  # no bend: the plane is kept for the next one
            strip.append(0.0)
            continue
        axis /= size
        rotations.append(0.0 if plane is None else _signed_angle(plane, axis, d[i - 1]))
        plane = axis
        e1 = frames[i][0]
        strip.append(math.acos(float(np.clip(abs(axis @ e1), 0.0, 1.0))))
    closing = math.atan2(float(np.linalg.norm(np.cross(d[-1], d[0]))), float(d[-1] @ d[0]))
    return BendTable(feed_mm=lengths[:-1].copy(), rotation_deg=np.degrees(rotations), bend_deg=np.degrees(bends),
                     strip_angle_deg=np.degrees(strip), final_feed_mm=float(lengths[-1]), vertices_mm=vertices,
                     closing_deg=math.degrees(closing))


def polyline_from_steps(feed_mm, rotation_deg, bend_deg, final_feed_mm: float, start_mm, direction,
                        bend_axis) -> np.ndarray:
    """The polyline (mm) a bender makes from the steps, starting at ``start_mm`` along ``direction``.

    ``bend_axis`` is the first bend's axis (a unit vector normal to ``direction``). The
    inverse of :func:`bend_table`, for checking a table.
    """
    point = np.asarray(start_mm, dtype=float)
    d = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    axis = np.asarray(bend_axis, dtype=float)
    out = [point]
    for feed, rotation, bend in zip(feed_mm, np.radians(rotation_deg), np.radians(bend_deg)):
        point = point + feed * d
        out.append(point)
        axis = _rotate(axis, d, rotation)
        d = _rotate(d, axis, bend)
    out.append(point + final_feed_mm * d)
    return np.array(out)


def _rotate(v: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """``v`` turned by ``angle`` (rad) about the unit ``axis`` (Rodrigues)."""
    return (v * math.cos(angle) + np.cross(axis, v) * math.sin(angle)
            + axis * float(axis @ v) * (1.0 - math.cos(angle)))


def write_bend_table(ring: Ring, path: str | Path, step_mm: float = BEND_STEP_MM) -> Path:
    """The bend table as CSV: one row per step (feed, rotation, bend, strip angle), then the final feed."""
    import csv
    import io

    table = bend_table(ring, step_mm)
    text = io.StringIO()
    text.write(f"# {ring.description}: rest shape as bender steps from the joint at s = "
               f"{JOINT_FRACTION:g} L; strip length {ring.length / MM:.3f} mm; lengths in mm, angles in degrees\n")
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(["step", "feed_mm", "rotation_deg", "bend_deg", "strip_angle_deg"])
    for k, row in enumerate(zip(table.feed_mm, table.rotation_deg, table.bend_deg, table.strip_angle_deg), 1):
        writer.writerow([k, *(f"{v:.6f}" for v in row)])
    writer.writerow([len(table.feed_mm) + 1, f"{table.final_feed_mm:.6f}", "", "", ""])
    path = Path(path)
    with atomic_path(path) as tmp:
        tmp.write_text(text.getvalue())
    return path
