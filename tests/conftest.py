"""Shared fixtures: folds are cached per session so each ring is solved once."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ringfold import CircleRing, PolygonRing, fold, summarize


@pytest.fixture(scope="session")
def folded():
    """``folded(sides, c, **kw)`` -> (result, summary), cached; ``sides=None`` is the circle."""
    cache = {}

    def get(sides, curvature=0.0, **kwargs):
        key = (sides, curvature, tuple(sorted(kwargs.items())))
        if key not in cache:
            ring = CircleRing() if sides is None else PolygonRing(sides, curvature)
            result = fold(ring, **kwargs)
            cache[key] = (result, summarize(result))
        return cache[key]

    return get


def check_path_invariants(result, *, residual_tol=1e-9, quaternion_tol=1e-6):
    """Invariants every rod-model path must satisfy (used on every path the tests make).

    - the Newton residual of every accepted point is below ``residual_tol`` (the solver
      tolerance is 1e-10; 1e-9 allows the final fixed-theta solve);
    - the quaternions stay unit to ``quaternion_tol`` (RK4 does not conserve |q|
      exactly; the drift is O(h^4), ~1e-7 at the default mesh);
    - theta starts at 0 and the arclength increases;
    - special points lie inside their brackets;
    - the stability parity only flips where det(J) changes sign.
    """
    p = result.path
    assert p.theta[0] == 0.0
    assert np.all(np.diff(p.arclength) > 0)
    assert np.max(p.residual_norm) <= residual_tol
    assert np.max(p.frame_error) <= quaternion_tol
    for sp in result.special_points:
        lo, hi = p.arclength[sp.index], p.arclength[sp.index + 1]
        assert lo <= sp.s <= hi
        lam_lo, lam_hi = sorted((p.theta[sp.index], p.theta[sp.index + 1]))
        # a turning point's theta may overshoot both ends of the bracket, but only slightly
        assert lam_lo - 0.05 <= sp.lam <= lam_hi + 0.05
    flips = np.flatnonzero(np.diff(p.stability_parity) != 0)
    assert set(flips) == {sp.index for sp in result.special_points}
