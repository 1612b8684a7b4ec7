"""ringfold: snap-folding of elastic rings ("ring origami").

Describe a ring, its section and material; fold it by a prescribed bending angle at two
loading points; read the moment and energy curves, the snapping point, the stable states,
the classification and the folded shape with its packing ratio.

>>> from ringfold import PolygonRing, fold, summarize
>>> result = fold(PolygonRing(sides=6, curvature=-1.8))      # doctest: +SKIP
>>> summarize(result).packing_ratio                          # doctest: +SKIP

The public API is what this module exports; everything else is private. Plotting lives
in :mod:`ringfold.plotting` (imports matplotlib) and is not imported here.
"""

from .analysis import FoldState, FoldSummary, folded_shape, snapping_point, summarize, unloaded_equilibria, zero_crossings
from .continuation import ContinuationSettings
from .fold import Configuration, FoldResult, FoldStatus, Loading, Model, fold
from .geometry import CircleRing, CurvatureOutOfRange, PolygonRing, Ring, SizeConvention, admissible_curvature_range
from .rod import RodOptions, SymmetricEnd
from .section import Material, Section, Stiffness

__version__ = "0.1.0"

__all__ = [
    "CircleRing",
    "Configuration",
    "ContinuationSettings",
    "CurvatureOutOfRange",
    "FoldResult",
    "FoldState",
    "FoldStatus",
    "FoldSummary",
    "Loading",
    "Material",
    "Model",
    "PolygonRing",
    "Ring",
    "RodOptions",
    "Section",
    "SizeConvention",
    "Stiffness",
    "SymmetricEnd",
    "admissible_curvature_range",
    "fold",
    "folded_shape",
    "snapping_point",
    "summarize",
    "unloaded_equilibria",
    "zero_crossings",
]
