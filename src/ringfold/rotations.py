"""Quaternions and material frames (SPEC section 3 conventions).

Contract: small, vectorized helpers shared by the models. A unit quaternion ``q = (q0,
q1, q2, q3)`` (scalar first, Hamilton product) represents the rotation whose matrix has
the material directors ``e1, e2, e3`` as columns; the SPEC's matrix ``Q`` has them as
rows. Frames are returned as arrays ``(..., 3, 3)`` with rows ``e1, e2, e3``.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["frames_from_quaternions", "quaternion_from_frame", "quaternion_product", "times_e3_rotation"]


def quaternion_product(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product ``p q`` of quaternions (..., 4), scalar first."""
    p0, pv = p[..., :1], p[..., 1:]
    q0, qv = q[..., :1], q[..., 1:]
    return np.concatenate([p0 * q0 - np.sum(pv * qv, axis=-1, keepdims=True),
                           p0 * qv + q0 * pv + np.cross(pv, qv)], axis=-1)


def times_e3_rotation(q: np.ndarray, c: float, s: float) -> np.ndarray:
    """``q (c, 0, 0, s)``: the Hamilton product with a rotation about the body ``e3``."""
    q0, q1, q2, q3 = q
    return np.array([q0 * c - q3 * s, q1 * c + q2 * s, q2 * c - q1 * s, q3 * c + q0 * s])


def quaternion_from_frame(R: np.ndarray) -> np.ndarray:
    """Unit quaternions (n, 4) whose rotation matrices have columns ``R[:, :, k]``."""
    n = R.shape[0]
    q = np.empty((n, 4))
    tr = R[:, 0, 0] + R[:, 1, 1] + R[:, 2, 2]
    for i in range(n):
        m = R[i]
        # Shepperd: pick the largest of 4 q0^2, 4 q1^2, ... for accuracy
        cands = (tr[i], m[0, 0], m[1, 1], m[2, 2])
        k = int(np.argmax(cands))
        if k == 0:
            r = math.sqrt(1.0 + tr[i]) * 2
            q[i] = (0.25 * r, (m[2, 1] - m[1, 2]) / r, (m[0, 2] - m[2, 0]) / r, (m[1, 0] - m[0, 1]) / r)
        elif k == 1:
            r = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
            q[i] = ((m[2, 1] - m[1, 2]) / r, 0.25 * r, (m[0, 1] + m[1, 0]) / r, (m[0, 2] + m[2, 0]) / r)
        elif k == 2:
            r = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
            q[i] = ((m[0, 2] - m[2, 0]) / r, (m[0, 1] + m[1, 0]) / r, 0.25 * r, (m[1, 2] + m[2, 1]) / r)
        else:
            r = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
            q[i] = ((m[1, 0] - m[0, 1]) / r, (m[0, 2] + m[2, 0]) / r, (m[1, 2] + m[2, 1]) / r, 0.25 * r)
    return q / np.linalg.norm(q, axis=1)[:, None]


def frames_from_quaternions(q: np.ndarray) -> np.ndarray:
    """Frames (..., 3, 3) with rows ``e1, e2, e3`` (SPEC 3's ``Q``) of quaternions (..., 4)."""
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    q0, q1, q2, q3 = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    F = np.empty(q.shape[:-1] + (3, 3))
    F[..., 0, :] = 2 * np.stack([q0**2 + q1**2 - 0.5, q1 * q2 + q0 * q3, q1 * q3 - q0 * q2], axis=-1)
    F[..., 1, :] = 2 * np.stack([q1 * q2 - q0 * q3, q0**2 + q2**2 - 0.5, q2 * q3 + q0 * q1], axis=-1)
    F[..., 2, :] = 2 * np.stack([q1 * q3 + q0 * q2, q2 * q3 - q0 * q1, q0**2 + q3**2 - 0.5], axis=-1)
    return F
