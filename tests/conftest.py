"""Shared fixtures: folds are cached per session so each ring is solved once.

Shared helpers that tests import live in :mod:`tests.support`; the invariant checker every
path is run through is :func:`ringfold.testing.check_path_invariants`.
"""

from __future__ import annotations

import pytest

from ringfold import CircleRing, PolygonRing, fold, summarize
from ringfold.testing import check_path_invariants


@pytest.fixture(scope="session")
def folded():
    """``folded(sides, c, **kw)`` -> (result, summary), cached; ``sides=None`` is the circle.

    Every path it makes passes :func:`ringfold.testing.check_path_invariants`.
    """
    cache = {}

    def get(sides, curvature=0.0, **kwargs):
        key = (sides, curvature, tuple(sorted(kwargs.items())))
        if key not in cache:
            ring = CircleRing() if sides is None else PolygonRing(sides, curvature)
            result = fold(ring, **kwargs)
            check_path_invariants(result)
            cache[key] = (result, summarize(result))
        return cache[key]

    return get
