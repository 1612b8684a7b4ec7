"""Conventions a ring is described in, kept free of numerics so the command line can offer them at once."""

from __future__ import annotations

import enum

from .limits import refuse_enum_value

__all__ = ["SizeConvention"]


class SizeConvention(enum.Enum):
    """How a curved polygon is sized from ``R0`` (SPEC section 1).

    ``LENGTH``: each side keeps the straight reference side length ``2 R0 sin(pi/n)``.
    ``CIRCUMRADIUS``: the outermost points of the sharp-cornered polygon lie on the circle
    of radius ``R0`` (vertices for concave and slightly convex sides, side midpoints once
    they bulge beyond the vertices). ``SOURCE`` (default): ``LENGTH`` for concave sides,
    ``CIRCUMRADIUS`` for convex ones; continuous at ``c = 0``.

    In every convention a corner arc of radius ``rc`` is inserted at each vertex and turns
    the tangent by whatever the vertex needs; sides are never trimmed.
    """

    _missing_ = classmethod(refuse_enum_value)

    LENGTH = "length"
    CIRCUMRADIUS = "circumradius"
    SOURCE = "source"
