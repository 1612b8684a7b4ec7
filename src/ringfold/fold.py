"""Fold a ring: ``fold(spec) -> FoldResult`` (SPEC sections 2-4).

Contract: take immutable specifications (ring, section, material, loading and solver
options), choose the model, and return its frozen :class:`~ringfold.results.FoldResult`.
Interpretation (snapping point, stable states, packing...) lives in
:mod:`ringfold.analysis`; this module only dispatches.
"""

from __future__ import annotations

from collections.abc import Callable

from .continuation import ContinuationSettings
from .geometry import Ring
from .results import Configuration, FoldPath, FoldResult, FoldStatus, Loading, Model
from .section import Material, Section

__all__ = ["Configuration", "FoldPath", "FoldResult", "FoldStatus", "Loading", "Model", "fold"]


def fold(ring: Ring, section: Section = Section(), material: Material = Material(), *,
         loading: Loading = Loading(), model: Model = Model.ROD, options=None,
         continuation: ContinuationSettings | None = None,
         progress: Callable[[float], None] | None = None) -> FoldResult:
    """Fold ``ring`` from ``theta = 0`` to ``loading.theta_end`` (SPEC 2-4).

    Parameters
    ----------
    ring
        A ring specification; the rod model needs two mirror symmetries (even ``n``).
    section, material
        Strip section (m) and material (Pa); defaults are the source study's specimen.
    loading
        :class:`Loading`.
    model
        :class:`Model`.
    options
        The model's discretization options (default: the model's defaults), e.g.
        :class:`~ringfold.rod.RodOptions` for ``Model.ROD``.
    continuation
        Step control of the path following (default: the model's defaults).
    progress
        Called with the fraction of ``theta_end`` reached so far.

    Returns
    -------
    FoldResult
    """
    model = Model(model)
    if model is Model.ROD:
        from .rod import RodOptions
        from .rod.solve import solve

        if options is None:
            options = RodOptions()
        if not isinstance(options, RodOptions):
            raise TypeError(f"options for the rod model must be RodOptions, got {type(options).__name__}")
        return solve(ring, section, material, loading, options, continuation or ContinuationSettings(), progress)
    if model is Model.DER:
        from .der import DEROptions
        from .der.solve import solve as solve_der

        if options is None:
            options = DEROptions()
        if not isinstance(options, DEROptions):
            raise TypeError(f"options for the full-ring model must be DEROptions, got {type(options).__name__}")
        return solve_der(ring, section, material, loading, options, continuation, progress)
    if model is Model.FE:
        from .fe import FEOptions
        from .fe import solve as solve_fe

        if options is None:
            options = FEOptions()
        if not isinstance(options, FEOptions):
            raise TypeError(f"options for the finite-element model must be FEOptions, got {type(options).__name__}")
        return solve_fe(ring, section, material, loading, options, progress=progress)
    raise ValueError(f"model {model.value!r} is not available; allowed: {[m.value for m in Model]}")
