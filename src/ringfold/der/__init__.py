"""The full-ring discrete elastic rod (SPEC 5): no symmetry assumed.

Modules: :mod:`~ringfold.der.options` (the settings, light to import),
:mod:`~ringfold.der._kernels` (compiled energy, gradient and sparse Hessian),
:mod:`~ringfold.der.contact` (compiled self-contact barrier, candidate pairs, gaps),
:mod:`~ringfold.der.model` (mesh and continuation problem), :mod:`~ringfold.der.solve`
(the fold, with stability). This package imports nothing of :mod:`ringfold.rod` or
:mod:`ringfold.fe`.
"""

from .options import ContactOptions, DEROptions

__all__ = ["ContactOptions", "DEROptions"]
