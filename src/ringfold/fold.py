"""Fold a ring: ``fold(spec) -> FoldResult``, one verb over a registry of models (SPEC 2-4).

Contract: take immutable specifications (ring, section, material, loading and the
model's typed options), check that the model can honour them, and return the model's
frozen :class:`~ringfold.results.FoldResult`. :data:`MODELS` maps every
:class:`~ringfold.results.Model` to what it takes (its options type, whether it follows
the path with :class:`~ringfold.continuation.ContinuationSettings`, which rings it can
represent) and to its solver, which is imported only when a fold runs. Interpretation
(snapping point, stable states, packing...) lives in :mod:`ringfold.analysis`.

What this module does not do: solve anything itself, or pick a model silently: a
model that cannot fold a ring, or options it cannot honour, are errors that say why.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass

from .continuation import ContinuationSettings
from .der.options import DEROptions
from .fe.options import FEOptions, ModelPart
from .geometry import Ring
from .results import Configuration, FoldPath, FoldResult, FoldStatus, Loading, Model
from .rod.options import RodOptions
from .section import Material, Section

__all__ = ["MODELS", "Configuration", "FoldPath", "FoldResult", "FoldStatus", "Loading", "Model", "ModelEntry",
           "ModelNotApplicable", "ModelOptions", "applicable_models", "check_applicable", "fold"]

#: The options of any model.
ModelOptions = RodOptions | DEROptions | FEOptions


@dataclass(frozen=True)
class ModelEntry:
    """What one model takes and where its solver lives.

    Attributes
    ----------
    model : Model
    name : str
        Human name (``"symmetric quarter-ring Kirchhoff rod"``).
    options_type : type
        The frozen options class the model takes.
    solver : str
        ``"module:function"`` of the solver, called as
        ``solver(ring, section, material, loading, options, continuation, progress)``
        (``continuation`` omitted for models that do not follow the path themselves).
    follows_path : bool
        Whether the model takes :class:`~ringfold.continuation.ContinuationSettings`.
    """

    model: Model
    name: str
    options_type: type
    solver: str
    follows_path: bool

    def solve_function(self) -> Callable[..., FoldResult]:
        module, function = self.solver.split(":")
        return getattr(importlib.import_module(module), function)


#: Every model of the package.
MODELS: dict[Model, ModelEntry] = {
    Model.ROD: ModelEntry(Model.ROD, "symmetric quarter-ring Kirchhoff rod", RodOptions, "ringfold.rod.solve:solve",
                          follows_path=True),
    Model.DER: ModelEntry(Model.DER, "full-ring discrete elastic rod", DEROptions, "ringfold.der.solve:solve",
                          follows_path=True),
    Model.FE: ModelEntry(Model.FE, "CalculiX beam finite elements", FEOptions, "ringfold.fe.solve:solve",
                         follows_path=False),
}

_SYMMETRY_REASON = ("the symmetric {what} needs two mirror axes through opposite loading corners (an even number of "
                    "sides and one layer, a circle, or an arc chain declared symmetric)")


class ModelNotApplicable(ValueError):
    """A model that cannot represent a ring (the message says why and what to use instead).

    Attributes
    ----------
    model : Model
    ring : Ring
    reason : str
        Why, without the remedy (front ends add theirs with :meth:`advice`).
    """

    def __init__(self, model: Model, ring: Ring, reason: str):
        self.model, self.ring, self.reason = model, ring, reason
        super().__init__(self.advice("use the full-ring model (Model.DER)"))

    def advice(self, remedy: str) -> str:
        """The message with ``remedy`` in the caller's terms (``"use --model der"``)."""
        return f"{self.ring.description}: {self.reason}; {remedy}"


def check_applicable(ring: Ring, model: Model | str, options: ModelOptions | None = None) -> None:
    """Raise :class:`ModelNotApplicable` when ``model`` cannot fold ``ring`` with ``options``.

    The rod model solves a quarter of the ring and the finite-element model by default a
    symmetric half: both need the ring's two mirror axes (the FE model's full ring,
    ``FEOptions(part="full")``, does not). The full-ring model folds any ring.
    """
    model = Model(model)
    if model is Model.ROD and not ring.has_double_mirror_symmetry:
        raise ModelNotApplicable(model, ring, _SYMMETRY_REASON.format(what="rod model"))
    if model is Model.FE and not ring.has_double_mirror_symmetry:
        part = options.part if isinstance(options, FEOptions) else FEOptions().part
        if part is not ModelPart.FULL:
            raise ModelNotApplicable(model, ring, _SYMMETRY_REASON.format(what=f"{part.value}-ring FE model"))


def applicable_models(ring: Ring) -> tuple[Model, ...]:
    """The package's own models (rod, full ring) that can fold ``ring``, rod first."""
    out = []
    for model in (Model.ROD, Model.DER):
        try:
            check_applicable(ring, model)
        except ModelNotApplicable:
            continue
        out.append(model)
    return tuple(out)


def _resolve_model(model: Model | str | None, options: ModelOptions | None) -> Model:
    if model is None:
        if options is None:
            return Model.ROD
        for entry in MODELS.values():
            if isinstance(options, entry.options_type):
                return entry.model
        raise TypeError(f"options of type {type(options).__name__} belong to no model; allowed: "
                        f"{', '.join(e.options_type.__name__ for e in MODELS.values())}")
    try:
        return Model(model)
    except ValueError:
        raise ValueError(f"model {model!r} is not available; allowed: {[m.value for m in Model]}") from None


def fold(ring: Ring, section: Section = Section(), material: Material = Material(), *,
         loading: Loading = Loading(), model: Model | str | None = None, options: ModelOptions | None = None,
         continuation: ContinuationSettings | None = None,
         progress: Callable[[float], None] | None = None) -> FoldResult:
    """Fold ``ring`` from ``theta = 0`` to ``loading.theta_end`` (SPEC 2-4).

    Parameters
    ----------
    ring
        A ring specification (:mod:`ringfold.geometry`).
    section, material
        Strip section (m) and material (Pa); defaults are the source study's specimen.
    loading
        :class:`Loading`.
    model
        :class:`Model` (or its value). Default: the model the ``options`` belong to, else
        the rod model.
    options
        The model's options (:class:`~ringfold.rod.RodOptions`,
        :class:`~ringfold.der.DEROptions` or :class:`~ringfold.fe.FEOptions`); default:
        the model's defaults.
    continuation
        Step control of the path following (default: the model's own); only for the
        models that follow the path themselves (rod, full ring).
    progress
        Called with the fraction of ``theta_end`` reached so far.

    Returns
    -------
    FoldResult
        Its ``status`` says whether the path reached ``theta_end`` and, if not, why; the
        converged part of the path is kept.

    Raises
    ------
    ModelNotApplicable
        When the model cannot represent the ring (e.g. the rod model and an odd polygon).
    TypeError
        When ``options`` are not the model's, or ``continuation`` is given to a model that
        does not take it.
    """
    model = _resolve_model(model, options)
    entry = MODELS[model]
    if options is None:
        options = entry.options_type()
    if not isinstance(options, entry.options_type):
        raise TypeError(f"options for the {entry.name} model ({model.value}) must be {entry.options_type.__name__}, "
                        f"got {type(options).__name__}")
    if continuation is not None and not entry.follows_path:
        raise TypeError(f"the {entry.name} model ({model.value}) does not take ContinuationSettings: its path is "
                        "followed by the external solver (set its steps with the model's options)")
    check_applicable(ring, model, options)
    solve = entry.solve_function()
    if entry.follows_path:
        return solve(ring, section, material, loading, options, continuation, progress)
    return solve(ring, section, material, loading, options, progress=progress)
