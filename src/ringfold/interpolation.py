"""Cubic Hermite interpolation on the unit interval (physics-free).

Contract: the four cubic Hermite basis functions and the interpolant, root and extremum
of one cubic piece given its end values and end slopes. Used wherever the package
interpolates between stored points that carry derivatives: centrelines between nodes
(the tangents are the slopes), path quantities between continuation points (the
derivatives along the path are the slopes), turning points of a branch.

On ``u in [0, 1]`` the piece through ``(0, a)`` and ``(1, b)`` with slopes ``ma`` and
``mb`` (already scaled by the interval length) is

    f(u) = h00(u) a + h10(u) ma + h01(u) b + h11(u) mb,

with ``h00 = 2u^3 - 3u^2 + 1``, ``h10 = u^3 - 2u^2 + u``, ``h01 = -2u^3 + 3u^2``,
``h11 = u^3 - u^2``; in powers of ``u``: ``f = a + ma u + c2 u^2 + c3 u^3`` with
``c2 = 3 (b - a) - 2 ma - mb`` and ``c3 = 2 (a - b) + ma + mb``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["hermite", "hermite_basis", "hermite_coefficients", "hermite_root", "hermite_stationary_points"]


def hermite_basis(u):
    """``(h00, h10, h01, h11)`` at ``u`` (scalar or array)."""
    return 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u, -2 * u**3 + 3 * u**2, u**3 - u**2


def hermite(a, b, ma, mb, u):
    """The cubic Hermite piece with end values ``a, b`` and end slopes ``ma, mb`` at ``u``.

    Broadcasts: ``a, b, ma, mb`` may be arrays (e.g. points) and ``u`` an array of
    fractions shaped to broadcast against them.
    """
    h00, h10, h01, h11 = hermite_basis(u)
    return h00 * a + h10 * ma + h01 * b + h11 * mb


def hermite_coefficients(a: float, b: float, ma: float, mb: float) -> tuple[float, float, float, float]:
    """Power-basis coefficients ``(c0, c1, c2, c3)`` of the piece: ``f = c0 + c1 u + c2 u^2 + c3 u^3``."""
    return a, ma, 3 * (b - a) - 2 * ma - mb, 2 * (a - b) + ma + mb


def hermite_root(a: float, b: float, ma: float, mb: float, target: float = 0.0) -> float:
    """The smallest root in ``[0, 1]`` of ``f(u) - target``.

    Falls back to the linear interpolant's root when the cubic has none there (the
    bracket is then too coarse for the slopes to be trusted), and to 0.5 when ``a = b``.
    """
    c0, c1, c2, c3 = hermite_coefficients(a - target, b - target, ma, mb)
    roots = np.roots([c3, c2, c1, c0]) if abs(c3) > 1e-300 else np.roots([c2, c1, c0])
    real = sorted(r.real for r in roots if abs(r.imag) < 1e-9 and -1e-12 <= r.real <= 1 + 1e-12)
    if real:
        return float(min(max(real[0], 0.0), 1.0))
    a, b = a - target, b - target
    return float(a / (a - b)) if a != b else 0.5


def hermite_stationary_points(a: float, b: float, ma: float, mb: float, *, imag_tol: float = 1e-9) -> list[float]:
    """The roots in ``[0, 1]`` of ``f'(u)``, increasing (empty when the piece is monotone)."""
    _, c1, c2, c3 = hermite_coefficients(a, b, ma, mb)
    roots = np.roots([3 * c3, 2 * c2, c1]) if abs(c3) > 1e-300 else np.roots([2 * c2, c1])
    return sorted(float(r.real) for r in roots if abs(r.imag) < imag_tol and 0.0 <= r.real <= 1.0)
