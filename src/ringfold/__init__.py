"""ringfold: snap-folding of elastic rings ("ring origami").

Describe a ring, its section and material; fold it by a prescribed bending angle at two
loading points; read the moment and energy curves, the snapping point, the stable states,
the classification and the folded shape with its packing ratio.

>>> from ringfold import PolygonRing, fold, summarize
>>> result = fold(PolygonRing(sides=6, curvature=-1.8))      # doctest: +SKIP
>>> summarize(result).packing_ratio                          # doctest: +SKIP

The public API is what this module exports. The package is layered (each layer imports
only the ones below it; ``pyproject.toml`` holds the contract the tests enforce): the
command line (:mod:`ringfold.cli`) over reports (:mod:`ringfold.report`), figures
(:mod:`ringfold.plotting`, the only importer of matplotlib), studies
(:mod:`ringfold.studies`) and sweeps (:mod:`ringfold.sweep`), over the model comparison
and data export, the specification builder, file I/O, :func:`fold` and the analysis,
over the three models (:mod:`ringfold.rod`, :mod:`ringfold.der`, :mod:`ringfold.fe`,
which never import each other), over the result types, and at the bottom geometry,
section, rotations, the physics-free continuation engine and shape analysis.
"""

from ._version import __version__
from .analysis import FoldState, FoldSummary, folded_shape, snapping_point, summarize, unloaded_equilibria, zero_crossings
from .continuation import ContinuationSettings
from .der.options import ContactOptions, DEROptions
from .fe.options import FEOptions, ModelPart, TorsionCalibration
from .fold import MODELS, ModelNotApplicable, applicable_models, check_applicable, fold
from .geometry import (ArcChainRing, CircleRing, CoiledPolygonRing, CurvatureOutOfRange, PolygonRing, Ring,
                       SizeConvention, admissible_curvature_range, eight_ring)
from .results import Configuration, FoldPath, FoldResult, FoldStatus, Loading, Model
from .rod.options import RodOptions, SymmetricEnd
from .section import Material, Section, Stiffness
from .specs import RingFamily, build_ring

__all__ = [
    "MODELS",
    "ArcChainRing",
    "CircleRing",
    "CoiledPolygonRing",
    "Configuration",
    "ContactOptions",
    "ContinuationSettings",
    "CurvatureOutOfRange",
    "DEROptions",
    "FEOptions",
    "FoldPath",
    "FoldResult",
    "FoldState",
    "FoldStatus",
    "FoldSummary",
    "Loading",
    "Material",
    "Model",
    "ModelNotApplicable",
    "ModelPart",
    "PolygonRing",
    "Ring",
    "RingFamily",
    "RodOptions",
    "Section",
    "SizeConvention",
    "Stiffness",
    "SymmetricEnd",
    "TorsionCalibration",
    "__version__",
    "admissible_curvature_range",
    "applicable_models",
    "build_ring",
    "check_applicable",
    "eight_ring",
    "fold",
    "folded_shape",
    "snapping_point",
    "summarize",
    "unloaded_equilibria",
    "zero_crossings",
]
