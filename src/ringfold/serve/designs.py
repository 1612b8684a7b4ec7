"""Requests of the designer to specifications: validation, units, the same builders as the CLI.

Contract: :class:`Design` (pydantic) is one ring, section and material in the units of
the command line (lengths in mm, ``E`` in GPa; the same names and defaults as
``ringfold fold``), :class:`FoldRequest` a live refold of one design by one page
(``client``, ``seq``: a newer request of the same client supersedes an older one) and
:class:`JobRequest` a fold run as a job (the full-ring model, or a slow rod fold).
:func:`fold_specs` turns a design into SI specifications through
:func:`ringfold.specs.build_ring`, :func:`ringfold.specs.check_validity`,
:func:`ringfold.fold.check_applicable` and :func:`ringfold.fold.check_cost`, so every
refusal carries the message of the Python API. :class:`StatesRequest` asks for the
stable-state catalog of a design (:func:`ringfold.states.catalog.state_catalog`) and
:func:`states_specs` checks it the same way (the full-ring model of the catalog's mesh
must be admissible and affordable) into :class:`StatesSpecs`, keyed like a fold.
:func:`parse_ring_file` reads an
uploaded ring file from bytes (size-limited, then :func:`ringfold.limits.parse_json`
and :func:`ringfold.ring_file.ring_from_dict`); nothing a client sends is ever used as a
file path. :func:`slider_range` gives the curvature slider's ends: the admissible range
rounded inward to the slider's step, so that both ends are accepted.

Every refusal is a :class:`DesignError` (a :class:`ValueError`) whose message names the
value and what is allowed; :func:`validation_message` turns pydantic's errors into
messages of the same kind.

What this module does not do: fold, or know anything of HTTP.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from ..fold import DEFAULT_MAX_SECONDS, ModelNotApplicable, ModelOptions, ProblemTooLarge, check_applicable, check_cost
from ..geometry import LAYER_COUNTS, Ring, SizeConvention, admissible_curvature_range
from ..limits import (LENGTH_RANGE, MAX_CHAIN_PIECES, MAX_INPUT_BYTES, MODULUS_RANGE, check_in_range,
                      parse_json)
from ..results import Loading, Model
from ..section import Material, Section
from ..units import GPA, MM

__all__ = ["CURVATURE_STEP", "LIVE_MAX_SECONDS", "MAX_LOOPS_RANGE", "MAX_NODES", "MAX_SIDES", "Design", "DesignError",
           "FoldRequest", "FoldSpecs", "JobRequest", "StatesRequest", "StatesSpecs", "contact_available", "fold_specs",
           "job_options", "parse_model", "parse_ring_file", "slider_range", "states_specs", "validation_message"]

#: Largest polygon: each side is a piece of the ring's chain, like the pieces of a ring
#: file (:data:`ringfold.limits.MAX_CHAIN_PIECES`). The cost check refuses large ones
#: long before (a 96-gon takes about 3 s with the rod model).
MAX_SIDES = MAX_CHAIN_PIECES

#: Largest node count a job may ask for (the cost check refuses beyond about 7000).
MAX_NODES = 20_000

#: A live refold whose estimated time (:func:`ringfold.fold.estimate_cost`) exceeds this
#: (s) is refused: it would freeze the slider; the page offers to run it as a job.
LIVE_MAX_SECONDS = 2.0

#: Largest loop count of the full-ring model's seeds a catalog may ask for (as
#: ``ringfold states --max-loops``).
MAX_LOOPS_RANGE = (1, 9)

#: Step of the curvature slider (its ends are the admissible range rounded inward to it).
CURVATURE_STEP = 1e-3

#: Lengths (mm) and moduli (GPa) the designer accepts: :mod:`ringfold.limits` in its units.
LENGTH_RANGE_MM = (LENGTH_RANGE[0] / MM, LENGTH_RANGE[1] / MM)
MODULUS_RANGE_GPA = (MODULUS_RANGE[0] / GPA, MODULUS_RANGE[1] / GPA)

#: Ring families by the names the page and the API use (the values of
#: :class:`ringfold.specs.RingFamily`).
FamilyName = Literal["polygon", "circle", "eight", "chain"]
SizeName = Literal["source", "length", "circumradius"]


class DesignError(ValueError):
    """A design the package refuses; the message is the API's (names the value and the range).

    Attributes
    ----------
    hint : str or None
        What the page can do about it, when there is something (e.g. run it as a job).
    """

    def __init__(self, message: str, hint: str | None = None):
        super().__init__(message)
        self.hint = hint


class Design(BaseModel):
    """One ring, section and material, in the command line's units and names (mm, GPa).

    ``family`` chooses the ring: ``polygon`` (``sides``, ``curvature``, ``corner_radius``,
    ``size``, ``layers``), ``circle`` (one layer), ``eight`` (the 8-shaped ring) or ``chain``
    (``ring_file``: a parsed ring file, see :mod:`ringfold.ring_file`). Values the chosen
    family does not use are ignored (the page sends every control). ``R0`` is ignored for
    a chain (the file carries its own).
    """

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)

    family: FamilyName = "polygon"
    sides: int = Field(6, description=f"number of sides n, 3 to {MAX_SIDES}")
    curvature: float = Field(0.0, description="side curvature c = R0 / Rn, within the admissible range")
    R0: float = Field(200.0, description="size R0 in mm")
    corner_radius: float = Field(5.0, description="corner radius rc in mm, at most R0")
    thickness: float = Field(0.5, description="strip thickness t in mm (in the ring's plane)")
    height: float = Field(2.0, description="strip height h in mm (out of the ring's plane)")
    E: float = Field(200.0, description="Young's modulus in GPa")
    nu: float = Field(0.3, description="Poisson's ratio, in (-1, 0.5)")
    size: SizeName = "source"
    layers: int = Field(1, description="layers of a coiled polygon: 1 or 2")
    ring_file: dict[str, Any] | None = Field(None, description="a parsed ring file (family 'chain')")

    @field_validator("sides")
    @classmethod
    def _sides_in_range(cls, value: int) -> int:
        if not 3 <= value <= MAX_SIDES:
            raise ValueError(f"sides {value} is not allowed: a polygon has an integer number of sides in "
                             f"[3, {MAX_SIDES}]")
        return value

    @field_validator("R0", "corner_radius", "thickness", "height")
    @classmethod
    def _length_in_range(cls, value: float, info) -> float:
        return check_in_range(info.field_name, value, *LENGTH_RANGE_MM, "mm")

    @field_validator("E")
    @classmethod
    def _modulus_in_range(cls, value: float) -> float:
        return check_in_range("E", value, *MODULUS_RANGE_GPA, "GPa")

    @field_validator("layers")
    @classmethod
    def _layers_defined(cls, value: int) -> int:
        if value not in LAYER_COUNTS:
            raise ValueError(f"layers {value} is not allowed: coiled rings are loaded at corner A of each layer, "
                             f"defined for {' and '.join(map(str, LAYER_COUNTS))} layers")
        return value

    @model_validator(mode="after")
    def _family_values(self) -> "Design":
        if self.family == "chain" and self.ring_file is None:
            raise ValueError("family 'chain' needs ring_file: upload a ring file")
        if self.family == "circle" and self.layers > 1:
            raise ValueError("a circle with layers > 1 is not offered: use a polygon with layers for coiled rings")
        if self.family == "polygon" and self.corner_radius > self.R0:
            raise ValueError(f"corner_radius {self.corner_radius:g} mm is not allowed: it must lie in "
                             f"(0, R0 = {self.R0:g} mm]")
        return self


_CLIENT_PATTERN = r"^[A-Za-z0-9_-]{1,64}$"


class FoldRequest(BaseModel):
    """A live refold (rod model) of ``design`` by page ``client``, its ``seq``-th request."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)

    design: Design = Field(default_factory=Design)
    client: str | None = Field(None, pattern=_CLIENT_PATTERN, description="the page's id (random, per tab)")
    seq: int = Field(0, ge=0, description="the page's request counter: a larger seq supersedes a smaller one")


class JobRequest(BaseModel):
    """A fold run as a job: the full-ring model (``der``) or a rod fold too slow for live."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)

    design: Design = Field(default_factory=Design)
    model: Literal["rod", "der"] = "der"
    nodes: int | None = Field(None, description=f"full-ring nodes, 12 to {MAX_NODES} (default 240 per layer)")
    perturbation: float = Field(0.0, ge=-1.0, le=1.0, description="symmetry-breaking imperfection in 1/R0")
    contact: bool = Field(False, description="self-contact of the strip (full-ring model)")

    @field_validator("nodes")
    @classmethod
    def _nodes_in_range(cls, value: int | None) -> int | None:
        if value is not None and not 12 <= value <= MAX_NODES:
            raise ValueError(f"nodes {value} is not allowed: the full-ring mesh takes an integer number of nodes in "
                             f"[12, {MAX_NODES}]")
        return value

    @model_validator(mode="after")
    def _options_of_the_model(self) -> "JobRequest":
        if self.model == "rod" and (self.nodes is not None or self.perturbation or self.contact):
            raise ValueError("nodes, perturbation and contact apply to the full-ring model: choose model 'der'")
        if self.contact and not contact_available():
            raise ValueError("this installation's full-ring model has no self-contact (DEROptions.contact)")
        return self


class StatesRequest(BaseModel):
    """The stable-state catalog of ``design`` (:func:`ringfold.states.catalog.state_catalog`), run as a job.

    ``model`` chooses the searching models as ``ringfold states --model`` does: ``auto``
    (those that apply to the ring, rod first), ``rod`` (the symmetric rod model's branches
    only: symmetric rings) or ``der`` (the full-ring model only).
    """

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)

    design: Design = Field(default_factory=Design)
    model: Literal["auto", "rod", "der"] = "auto"
    max_loops: int = Field(5, description=f"largest loop count of the full-ring model's seeds, "
                                          f"{MAX_LOOPS_RANGE[0]} to {MAX_LOOPS_RANGE[1]}")

    @field_validator("max_loops")
    @classmethod
    def _loops_in_range(cls, value: int) -> int:
        low, high = MAX_LOOPS_RANGE
        if not low <= value <= high:
            raise ValueError(f"max_loops {value} is not allowed: the full-ring model's seeds have an integer number of "
                             f"loops in [{low}, {high}]")
        return value


def contact_available() -> bool:
    """Whether the installed full-ring model takes self-contact (``DEROptions.contact``)."""
    from ..der.options import DEROptions

    return "contact" in {f.name for f in dataclasses.fields(DEROptions)}


@dataclass(frozen=True)
class FoldSpecs:
    """The SI specifications of one fold, and the key the results cache knows it by."""

    ring: Ring
    section: Section
    material: Material
    model: Model
    options: ModelOptions
    loading: Loading = Loading()

    @cached_property
    def key(self) -> str:
        """:func:`ringfold.io.spec_key` of every specification (same inputs, same numerics)."""
        from ..io import spec_key

        return spec_key(self.ring, self.section, self.material, self.loading, self.model, self.options)


@dataclass(frozen=True)
class StatesSpecs:
    """The SI specifications of one state catalog, and the key the results cache knows it by."""

    ring: Ring
    section: Section
    material: Material
    models: tuple[Model, ...]
    max_loops: int = 5

    @cached_property
    def key(self) -> str:
        """:func:`ringfold.io.spec_key` of every specification (distinct from any fold's key)."""
        from ..io import spec_key

        return spec_key("state catalog", self.ring, self.section, self.material, self.models, self.max_loops)

    def arguments(self) -> tuple:
        """``(ring, section, material, models, max_loops)``: what the job's worker process receives."""
        return self.ring, self.section, self.material, self.models, self.max_loops


def _ring(design: Design) -> Ring:
    """The ring of ``design`` in SI units (:func:`ringfold.specs.build_ring`)."""
    from ..specs import RingFamily, build_ring

    return build_ring(RingFamily(design.family), sides=design.sides, curvature=design.curvature, R0=design.R0 * MM,
                      corner_radius=design.corner_radius * MM, size=SizeConvention(design.size),
                      layers=design.layers if design.family in ("polygon", "circle") else 1,
                      layer_offset=design.height * MM, chain=design.ring_file)


def fold_specs(design: Design, model: Model | str = Model.ROD, options: ModelOptions | None = None, *,
               max_seconds: float = DEFAULT_MAX_SECONDS, too_slow_hint: str | None = None) -> FoldSpecs:
    """The specifications of ``design`` folded by ``model``, checked as :func:`ringfold.fold` checks them.

    Parameters
    ----------
    design
        A validated design (mm, GPa).
    model
        :class:`~ringfold.results.Model` (rod or full ring).
    options
        The model's options (default: its defaults).
    max_seconds
        Refuse folds whose estimated time exceeds this (default: the package's limit,
        :data:`ringfold.fold.DEFAULT_MAX_SECONDS`).
    too_slow_hint
        The :attr:`DesignError.hint` of a fold refused for its cost.

    Raises
    ------
    DesignError
        With the message of the specification, validity, applicability or cost check.
    """
    from ..fold import MODELS
    from ..specs import check_validity

    model = Model(model)
    if options is None:
        options = MODELS[model].options_type()
    try:
        ring = _ring(design)
        section = Section(thickness=design.thickness * MM, height=design.height * MM)
        material = Material(youngs_modulus=design.E * GPA, poisson_ratio=design.nu)
        check_validity(ring, section)
    except (ValueError, KeyError, TypeError) as exc:
        raise DesignError(str(exc)) from None
    try:
        check_applicable(ring, model, options)
    except ModelNotApplicable as exc:
        raise DesignError(exc.advice("choose the full-ring model (it runs as a job)"),
                          hint="full ring") from None
    try:
        check_cost(ring, model, options, max_seconds)
    except ProblemTooLarge as exc:
        raise DesignError(str(exc), hint=too_slow_hint) from None
    return FoldSpecs(ring, section, material, model, options)


def states_specs(request: StatesRequest) -> StatesSpecs:
    """The specifications of a catalog request, checked as a fold of its full-ring mesh is.

    The design goes through :func:`fold_specs` with the full-ring model at the catalog's
    mesh (:data:`ringfold.states.der.STATE_NODES` per layer), so a design is refused with
    the same messages as a fold, and a ring too large for the full-ring model is refused
    before any work. The models are those of ``ringfold states --model``: ``auto`` the
    applicable ones (:func:`ringfold.fold.applicable_models`), ``rod`` refused for a ring
    without two mirror axes with the API's reason.

    Raises
    ------
    DesignError
    """
    from ..der.options import DEROptions
    from ..fold import applicable_models
    from ..states.der import STATE_NODES

    design = request.design
    layers = design.layers if design.family == "polygon" else 1
    specs = fold_specs(design, Model.DER, DEROptions(nodes=STATE_NODES * layers))
    if request.model == "auto":
        models = tuple(m for m in applicable_models(specs.ring) if m in (Model.ROD, Model.DER))
    else:
        models = (Model(request.model),)
        try:
            check_applicable(specs.ring, models[0])
        except ModelNotApplicable as exc:
            raise DesignError(exc.advice("search with model 'auto' or 'der'")) from None
    return StatesSpecs(specs.ring, specs.section, specs.material, models, request.max_loops)


def job_options(request: JobRequest) -> ModelOptions:
    """The model options of a job request (:class:`~ringfold.der.DEROptions` for ``der``)."""
    from ..der.options import DEROptions
    from ..rod.options import RodOptions

    if request.model == "rod":
        return RodOptions()
    extra = {"contact": True} if request.contact else {}
    try:
        return DEROptions(nodes=request.nodes, perturbation=request.perturbation, **extra)
    except ValueError as exc:
        raise DesignError(str(exc)) from None


def parse_ring_file(data: bytes, *, max_bytes: int = MAX_INPUT_BYTES) -> tuple[dict, Ring]:
    """The mapping and the ring of an uploaded ring file (JSON bytes, never a path).

    The same checks as :func:`ringfold.ring_file.read_ring_file` in memory: at most
    ``max_bytes`` bytes, UTF-8 text without NUL characters, JSON
    (:func:`ringfold.limits.parse_json`), then the schema and the ring's geometry
    (:func:`ringfold.ring_file.ring_from_dict`).

    Raises
    ------
    DesignError
        Saying what is wrong (the size, the encoding, the JSON, or the field and its range).
    """
    from ..ring_file import ring_from_dict

    where = "the ring file"
    if len(data) > max_bytes:
        raise DesignError(f"{where} has {len(data)} bytes; at most {max_bytes} are read")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise DesignError(f"{where} is not UTF-8 text (byte {exc.start})") from None
    if "\x00" in text:
        raise DesignError(f"{where} holds NUL characters; it is not a text file")
    try:
        mapping = parse_json(text, where)
        ring = ring_from_dict(mapping, source="ring file")
    except ValueError as exc:
        raise DesignError(str(exc)) from None
    return mapping, ring


def slider_range(sides: int, size: str = "source", step: float = CURVATURE_STEP) -> dict:
    """The curvature slider of a ``sides``-gon: the admissible range and its ends rounded inward.

    Returns
    -------
    dict
        ``{"low", "high"}`` (:func:`ringfold.geometry.admissible_curvature_range`) and
        ``{"slider_low", "slider_high", "step"}``: multiples of ``step`` inside the range
        (both accepted by :class:`~ringfold.geometry.PolygonRing`).
    """
    if isinstance(sides, bool) or not isinstance(sides, int) or not 3 <= sides <= MAX_SIDES:
        raise DesignError(f"sides {sides!r} is not allowed: a polygon has an integer number of sides in "
                          f"[3, {MAX_SIDES}]")
    try:
        low, high = admissible_curvature_range(sides, SizeConvention(size))
    except ValueError as exc:
        raise DesignError(str(exc)) from None
    decimals = max(0, -math.floor(math.log10(step)))
    # the slack absorbs the round-off of low / step for ends that are multiples of the step
    end_low = round(math.ceil(low / step - 1e-9) * step, decimals)
    end_high = round(math.floor(high / step + 1e-9) * step, decimals)
    if end_low < low:
        end_low = round(end_low + step, decimals)
    if end_high > high:
        end_high = round(end_high - step, decimals)
    return {"sides": sides, "size": size, "low": low, "high": high, "slider_low": end_low, "slider_high": end_high,
            "step": step}


def validation_message(error: ValidationError) -> str:
    """One message for pydantic's errors: the first error, its field, and how many more.

    A value refused by a validator of this module keeps the validator's message (the
    package's wording); other errors name the field and pydantic's reason.
    """
    errors = error.errors(include_url=False)
    if not errors:
        return str(error)
    first = errors[0]
    where = ".".join(str(part) for part in first.get("loc", ()) if part != "body") or "(request)"
    context = first.get("ctx") or {}
    if first.get("type") == "value_error" and "error" in context:
        text = str(context["error"])
    elif first.get("type") == "extra_forbidden":
        text = f"unknown field {where!r}"
    elif first.get("type") == "missing":
        text = f"{where} is missing"
    else:
        value = first.get("input")
        shown = repr(value) if not isinstance(value, (dict, list)) else type(value).__name__
        if len(shown) > 60:
            shown = shown[:57] + "..."
        text = f"{where} = {shown}: {first.get('msg', 'is not allowed')}"
    more = len(errors) - 1
    return text + (f" (and {more} more problem{'s' if more > 1 else ''})" if more else "")


def parse_model(model_class: type[BaseModel], text: str, where: str) -> BaseModel:
    """``model_class`` from JSON ``text`` (:func:`ringfold.limits.parse_json`), or a :class:`DesignError`."""
    try:
        data = parse_json(text, where)
        return model_class.model_validate(data)
    except ValidationError as exc:
        raise DesignError(validation_message(exc)) from None
    except ValueError as exc:
        raise DesignError(str(exc)) from None
