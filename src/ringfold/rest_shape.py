"""The rest shape of a ring's strip: its centreline and material frames before it is closed.

Each piece of the chain has constant natural curvatures ``(k1_0, k2_0, k3_0)``
(:attr:`ringfold.geometry.Segment.natural_curvatures`): the material frame ``(e1, e2, e3)``
(``e1`` along the height ``h``, ``e2`` along the thickness ``t``, ``e3`` the tangent; SPEC 3)
turns with the constant body angular velocity ``omega = (k1_0, k2_0, k3_0)`` per unit arc
length. Along a piece the frame is therefore ``R(s) = R_start exp(s [omega]_x)`` and the
centreline ``p(s) = p_start + R_start V(s) e3`` with
``V(s) = s I + (1 - cos ws) / w^2 [omega]_x + (ws - sin ws) / w^3 [omega]_x^2`` and
``w = |omega|``: exact, no integration error.

The strip starts at the first loading point (``s = 0``) with the position and frame it has
there in the flat, closed ring, so a stress-free flat ring's rest shape *is* the closed ring
(to round-off); a prestressed strip (the naturally straight one) or a strip curved out of
plane does not close: its deployed shape is an equilibrium the models find. This shape is
what a wire bender makes (:func:`ringfold.template.bend_table`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .geometry import Ring

__all__ = ["RestShape", "discrete_rest_curvatures", "rest_shape", "rest_shape_at"]


@dataclass(frozen=True)
class RestShape:
    """A sampled rest shape.

    Attributes
    ----------
    s : (n,) ndarray
        Arc length from the chain start in m, ``0`` to ``L_ring`` inclusive; every joint
        of the chain is a sample.
    points : (n, 3) ndarray
        Centreline positions in m, in the frame of the deployed ring (the flat ring lies in
        the ``E2-E3`` plane).
    frames : (n, 3, 3) ndarray
        Material frames: ``frames[i]`` has the directors ``e1, e2, e3`` as its rows.
    joints : (m + 1,) ndarray of int
        Sample index of each joint (chain start, the ends of each piece).
    """

    s: np.ndarray
    points: np.ndarray
    frames: np.ndarray
    joints: np.ndarray

    @property
    def closure_gap(self) -> float:
        """Distance in m between the strip's two ends (zero for a ring that rests closed)."""
        return float(np.linalg.norm(self.points[-1] - self.points[0]))


def _hat(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def _piece_maps(omega: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``exp(s W)`` and ``V(s) e3`` for ``W = [omega]_x`` at arc lengths ``s`` (series near ``w s = 0``)."""
    W = _hat(omega)
    W2 = W @ W
    w = float(np.linalg.norm(omega))
    x = w * s
    small = np.abs(x) < 1e-4
    safe_w = w if w > 0 else 1.0
    # exp(sW) = I + a W + b W^2, V = s I + b' W + c W^2 with a = sin(x)/w, b = (1 - cos x)/w^2, c = (x - sin x)/w^3
    a = np.where(small, s * (1 - x**2 / 6 + x**4 / 120), np.sin(x) / safe_w)
    b = np.where(small, s**2 * (0.5 - x**2 / 24 + x**4 / 720), (1 - np.cos(x)) / safe_w**2)
    c = np.where(small, s**3 * (1.0 / 6 - x**2 / 120 + x**4 / 5040), (x - np.sin(x)) / safe_w**3)
    eye = np.eye(3)
    rot = eye + a[:, None, None] * W + b[:, None, None] * W2
    e3 = np.array([0.0, 0.0, 1.0])
    disp = s[:, None] * e3 + b[:, None] * (W @ e3) + c[:, None] * (W2 @ e3)
    return rot, disp


def _start_frame(ring: Ring, start: float) -> tuple[np.ndarray, np.ndarray]:
    """Position and frame (rows ``e1, e2, e3``) of the flat, closed ring at arc length ``start``."""
    first = ring.positions([start])[0]
    tangent = ring.tangents([start])[0]
    e1 = np.array([1.0, 0.0, 0.0])  # out of the ring's plane; e2 = e3 x e1, so e1 x e2 = e3
    return first, np.stack([e1, np.cross(tangent, e1), tangent])


def rest_shape_at(ring: Ring, s, *, start: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Rest positions (n, 3, m) and frames (n, 3, 3) at arc lengths ``s`` (m) measured from ``start``.

    ``s`` must lie in ``[0, L_ring]``; the strip begins at ``start`` as in :func:`rest_shape`.
    """
    s = np.atleast_1d(np.asarray(s, dtype=float))
    if s.size and (s.min() < 0 or s.max() > ring.length * (1 + 1e-12)):
        raise ValueError(f"rest-shape arc lengths must lie in [0, L_ring = {ring.length:g} m]")
    position, frame = _start_frame(ring, start)
    points = np.empty((len(s), 3))
    frames = np.empty((len(s), 3, 3))
    s0 = 0.0
    pieces = [seg for seg in ring.pieces_from(start) if seg.length > 0.0]
    for k, seg in enumerate(pieces):
        last = k == len(pieces) - 1
        inside = (s >= s0) & ((s <= s0 + seg.length) if last else (s < s0 + seg.length))
        omega = np.asarray(seg.natural_curvatures, dtype=float)
        if inside.any():
            rot, disp = _piece_maps(omega, s[inside] - s0)
            frames[inside] = np.einsum("kji,jl->kil", rot, frame)
            points[inside] = position + disp @ frame
        rot, disp = _piece_maps(omega, np.array([seg.length]))
        frame, position = np.einsum("kji,jl->kil", rot, frame)[0], position + disp[0] @ frame
        s0 += seg.length
    return points, frames


def rest_shape(ring: Ring, spacing: float | None = None, *, start: float = 0.0,
               max_turning: float = math.radians(3.0)) -> RestShape:
    """The rest shape of ``ring``'s strip, sampled every ``spacing`` m at most (default ``R0 / 50``).

    The strip begins at arc length ``start`` (m; where its ends are joined, the chain start
    by default) with the position and frame the closed ring has there, and runs once round.
    Each piece is split into equal steps no longer than ``spacing`` and turning (bending and
    twisting together) by at most ``max_turning`` rad. ``s`` is measured from ``start``.
    """
    if spacing is None:
        spacing = ring.R0 / 50.0
    if not (spacing > 0 and math.isfinite(spacing)):
        raise ValueError(f"spacing must be a positive length in m, got {spacing}")
    position, frame = _start_frame(ring, start)
    s_all, points, frames, joints = [np.zeros(1)], [position[None]], [frame[None]], [0]
    s0 = 0.0
    for seg in ring.pieces_from(start):
        if seg.length == 0.0:
            joints.append(joints[-1])
            continue
        omega = np.asarray(seg.natural_curvatures, dtype=float)
        turning = float(np.linalg.norm(omega)) * seg.length
        n = max(1, math.ceil(seg.length / spacing), math.ceil(turning / max_turning))
        local = np.arange(1, n + 1) * (seg.length / n)
        rot, disp = _piece_maps(omega, local)
        # frames as rows: R = frame^T holds the directors as columns; new rows = (frame^T rot)^T = rot^T frame
        frames.append(np.einsum("kji,jl->kil", rot, frame))
        points.append(position + disp @ frame)
        s_all.append(s0 + local)
        frame, position = frames[-1][-1], points[-1][-1]
        s0 += seg.length
        joints.append(joints[-1] + n)
    return RestShape(np.concatenate(s_all), np.concatenate(points), np.concatenate(frames), np.array(joints))


def _edge_quaternions(ring: Ring, start: float, along: np.ndarray) -> np.ndarray:
    """Quaternions of the chord frames between consecutive rest points at ``along`` (m from ``start``)."""
    from .rotations import quaternion_from_frame

    points, _ = rest_shape_at(ring, along, start=start)
    _, mid_frames = rest_shape_at(ring, 0.5 * (along[:-1] + along[1:]), start=start)
    d3 = np.diff(points, axis=0)
    d3 /= np.linalg.norm(d3, axis=1)[:, None]
    e1 = mid_frames[:, 0]
    d1 = e1 - np.sum(e1 * d3, axis=1)[:, None] * d3
    d1 /= np.linalg.norm(d1, axis=1)[:, None]
    return quaternion_from_frame(np.stack([d1, np.cross(d3, d1), d3], axis=2))


def _vertex_vectors(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``2 vec(conj(a) b)`` for consecutive edge quaternions, the shorter rotation of the two signs."""
    b = b * np.where(np.sum(a * b, axis=1) < 0, -1.0, 1.0)[:, None]
    return 2.0 * np.stack([a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0] - a[:, 2] * b[:, 3] + a[:, 3] * b[:, 2],
                           a[:, 0] * b[:, 2] - a[:, 2] * b[:, 0] - a[:, 3] * b[:, 1] + a[:, 1] * b[:, 3],
                           a[:, 0] * b[:, 3] - a[:, 3] * b[:, 0] - a[:, 1] * b[:, 2] + a[:, 2] * b[:, 1]], axis=1)


def discrete_rest_curvatures(ring: Ring, s_nodes: np.ndarray) -> np.ndarray:
    """Integrated natural curvature vectors (N, 3) at the vertices of a discrete rod on ``s_nodes``.

    The discrete rod has nodes at arc lengths ``s_nodes`` (m from the chain start, once round
    in order, edge ``i`` from node ``i`` to ``i + 1``) and one frame per edge: the tangent along
    the chord, the height director the rest frame's ``e1`` at the edge's middle made normal
    to it. Vertex ``i`` joins edges ``i - 1`` and ``i``; its curvature vector is
    ``2 vec(conj(q_{i-1}) q_i)`` (the full-ring model's convention, in the frame of edge
    ``i - 1``). Both edges of a vertex come from one walk along the rest shape, so each vertex
    sees only its own stretch of strip: vertices ``0 .. N-2`` from the walk that starts at
    node ``N - 1``, vertex ``N - 1`` from one that starts at node ``N - 2``. For a stress-free
    flat ring these are the curvatures of the flat, closed ring's own edge frames.
    """
    s_nodes = np.asarray(s_nodes, dtype=float)
    L = ring.length
    N = len(s_nodes)
    main = np.concatenate([[0.0], np.mod(s_nodes[:-1] - s_nodes[-1], L), [L]])  # nodes N-1, 0, ..., N-2, N-1
    q = _edge_quaternions(ring, s_nodes[-1], main)  # edges N-1, 0, ..., N-2
    last = np.array([0.0, np.mod(s_nodes[-1] - s_nodes[-2], L), np.mod(s_nodes[0] - s_nodes[-2], L)])
    q_last = _edge_quaternions(ring, s_nodes[-2], last)  # edges N-2, N-1
    K = np.empty((N, 3))
    K[:N - 1] = _vertex_vectors(q[:-1], q[1:])
    K[N - 1] = _vertex_vectors(q_last[:1], q_last[1:])[0]
    return K
