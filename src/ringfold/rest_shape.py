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

__all__ = ["RestShape", "rest_shape"]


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
    first = ring.positions([start])[0]
    # the deployed frame at the start: e3 the tangent, e1 along E1 (out of the ring's plane), e2 = e3 x e1
    tangent = ring.tangents([start])[0]
    e1 = np.array([1.0, 0.0, 0.0])
    frame = np.stack([e1, np.cross(tangent, e1), tangent])  # rows e1, e2, e3; e1 x e2 = e3
    position = first.copy()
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
