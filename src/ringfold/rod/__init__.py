"""The symmetric quarter-ring Kirchhoff rod model (SPEC 3).

Modules: :mod:`~ringfold.rod.options` (the settings, light to import),
:mod:`~ringfold.rod._kernels` (compiled right-hand sides and variational equations),
:mod:`~ringfold.rod.model` (the shooting problem), :mod:`~ringfold.rod.solve` (the fold).
This package imports nothing of :mod:`ringfold.der` or :mod:`ringfold.fe`.
"""

from .options import RodOptions, SymmetricEnd

__all__ = ["RodOptions", "SymmetricEnd"]
