"""Design-space sweeps: parameter spaces as data, one fold per design, a crash-safe store.

Contract: a :class:`GridSpace` or :class:`RandomSpace` lists the designs (polygon ``n``,
layers, side curvature ``c`` or its fraction of the admissible range, ``rc/R0``, ``h/t``,
``nu``, model); :func:`design_specs` turns a :class:`Design` and the fixed
:class:`SweepSettings` into the specifications :func:`ringfold.fold.fold` takes;
:func:`evaluate_design` folds one design and returns its record (every summary quantity,
or the reason it failed); :func:`run_sweep` evaluates the designs not yet done and
consolidates everything into one labelled store (an :class:`xarray.Dataset` with one entry
along the ``design`` dimension per design, written to NetCDF).

Crash safety. The journal of a sweep is the folder ``<store>.parts/``: every finished
design's record is written there as ``<key>.json`` atomically (temporary file, ``fsync``,
``os.replace``), where ``key`` is :func:`ringfold.io.spec_key` of the design's physical
specifications (ring, section, material, model, options) and the summary mode. A sweep that
is killed loses at most the designs that were running; started again, it skips every
design whose part exists and rebuilds the store from the parts. The store is derived data:
delete it and the next run rebuilds it; delete the parts folder to start afresh. Two
sweeps sharing a parts folder share finished designs (same key, same result); they must not
run at the same time.

Failures are data: ``status`` is ``completed``, ``failed`` (the solver stopped before
``theta = pi``; the summary of the converged part is kept), ``invalid`` (the design was
rejected, e.g. a curvature outside the admissible range or the symmetric rod model asked
for a ring without two mirror axes) or ``error`` (an exception during the fold; kept in the
store and not journaled, so the next run retries it); ``message`` says why.

Summary modes (:class:`SummaryMode`). ``FULL`` stores :func:`ringfold.analysis.summarize`.
``FAST`` (the default, for throughput) computes the same quantities with the same
functions except the filled area behind the packing ratio (and the outline's turning
number): the outline is the chain through the configuration's nodes instead of
``summarize``'s cubic-Hermite resampling with 4 pieces per node interval (the area then
carries the second-order error of the node chords: below 0.5 % of the packing ratio on
the hexagons at the rod model's mesh, see ``tests/test_sweep.py``). All other fields are
``summarize``'s (it is ``summarize(result, outline_subdivisions=1)``).

What this module does not do: distribute work (that is :mod:`ringfold.sweep_backend`, the
only module that imports Dask), draw maps (:mod:`ringfold.design_maps`) or search
(:mod:`ringfold.inverse`). xarray is imported only by the store functions.
"""

from __future__ import annotations

import enum
import itertools
import json
import math
import os
import tempfile
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from .geometry import CoiledPolygonRing, PolygonRing, SegmentKind, SizeConvention, admissible_curvature_range
from .results import Model
from .section import Material, Section

__all__ = [
    "DESIGN_PARAMETERS",
    "Design",
    "GridSpace",
    "RandomSpace",
    "STORE_FIELDS",
    "SummaryMode",
    "SweepOutcome",
    "SweepSettings",
    "build_dataset",
    "design_key",
    "design_specs",
    "evaluate_design",
    "fast_summary",
    "folded_side_curvature",
    "load_store",
    "parse_axis",
    "parts_folder",
    "read_parts",
    "run_sweep",
    "save_store",
    "space_from_dict",
    "space_from_file",
    "write_part",
]

#: The parameters a design space may vary (``curvature_fraction`` replaces ``curvature``:
#: ``c = low + f (high - low)`` over the admissible range of that design's polygon).
DESIGN_PARAMETERS = ("sides", "layers", "curvature", "curvature_fraction", "corner_ratio", "aspect", "nu", "model")


#: Part of every journal key: bump it when what a stored record means changes (a field's
#: definition, the fast summary's algorithm), so journals of older sweeps are not reused.
SUMMARY_REVISION = "r1"


class SummaryMode(enum.Enum):
    """Which summary a sweep stores (see the module docstring)."""

    FAST = "fast"  # node-chord outline for the packing ratio
    FULL = "full"  # ringfold.analysis.summarize exactly


@dataclass(frozen=True)
class SweepSettings:
    """What every design of a sweep shares (SI units).

    Parameters
    ----------
    R0
        Ring size in m (results are normalized by it).
    thickness
        Strip thickness ``t`` in m; the height is ``h = aspect * t`` per design.
    youngs_modulus
        ``E`` in Pa (normalized answers do not depend on it).
    size
        :class:`~ringfold.geometry.SizeConvention` of the curved polygons.
    summary
        :class:`SummaryMode`.
    der_nodes_per_layer
        Nodes of the full-ring model per layer (coarser than its default 240 for speed).
    der_max_edge_turning
        Largest natural turning per edge of the full-ring model (rad).
    der_stability
        Compute the full-ring model's Hessian eigenvalues along the path (not needed by
        the summary's classification, which reads the moment; off for speed).
    """

    R0: float = 0.2
    thickness: float = 0.5e-3
    youngs_modulus: float = 200e9
    size: SizeConvention = SizeConvention.SOURCE
    summary: SummaryMode = SummaryMode.FAST
    der_nodes_per_layer: int = 120
    der_max_edge_turning: float = 0.15
    der_stability: bool = False

    def __post_init__(self) -> None:
        for name in ("R0", "thickness", "youngs_modulus", "der_max_edge_turning"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"SweepSettings.{name} must be a positive number, got {getattr(self, name)!r}")
            object.__setattr__(self, name, v)
        object.__setattr__(self, "size", SizeConvention(self.size))
        object.__setattr__(self, "summary", SummaryMode(self.summary))
        n = self.der_nodes_per_layer
        if isinstance(n, bool) or int(n) != n or n < 12:
            raise ValueError(f"SweepSettings.der_nodes_per_layer must be an integer >= 12, got {n!r}")
        object.__setattr__(self, "der_nodes_per_layer", int(n))
        object.__setattr__(self, "der_stability", bool(self.der_stability))

    def to_dict(self) -> dict:
        d = asdict(self)
        d["size"] = self.size.value
        d["summary"] = self.summary.value
        return d

    @classmethod
    def from_dict(cls, data: Mapping) -> "SweepSettings":
        known = {f.name for f in fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ValueError(f"unknown sweep settings {sorted(unknown)}; allowed: {sorted(known)}")
        return cls(**data)


_DEFAULTS = {"sides": 6, "layers": 1, "curvature": 0.0, "corner_ratio": 0.025, "aspect": 4.0, "nu": 0.3,
             "model": "rod"}


@dataclass(frozen=True)
class Design:
    """One point of a design space (dimensionless parameters).

    Parameters
    ----------
    sides
        Polygon ``n >= 3``.
    layers
        Layers of the coiled ring (1: single layer).
    curvature
        Side curvature ``c = R0 / Rn``.
    corner_ratio
        ``rc / R0``.
    aspect
        ``h / t``.
    nu
        Poisson's ratio.
    model
        ``"rod"`` or ``"der"`` (:class:`~ringfold.results.Model` values).
    curvature_fraction
        Where ``curvature`` sits in the polygon's admissible range (0: concave cusp, 1:
        convex cusp); NaN when the design was given by ``curvature`` directly.
    """

    sides: int = 6
    layers: int = 1
    curvature: float = 0.0
    corner_ratio: float = 0.025
    aspect: float = 4.0
    nu: float = 0.3
    model: str = "rod"
    curvature_fraction: float = math.nan

    def __post_init__(self) -> None:
        for name in ("sides", "layers"):
            v = getattr(self, name)
            integral = isinstance(v, (int, np.integer)) or (isinstance(v, float) and v.is_integer())
            if isinstance(v, bool) or not integral:
                raise ValueError(f"design parameter {name} must be an integer, got {v!r}")
            object.__setattr__(self, name, int(v))
        for name in ("curvature", "corner_ratio", "aspect", "nu", "curvature_fraction"):
            object.__setattr__(self, name, float(getattr(self, name)))
        allowed = [m.value for m in (Model.ROD, Model.DER)]
        if self.model not in allowed:
            raise ValueError(f"design model {self.model!r} is not allowed; allowed: {allowed}")

    def parameters(self) -> dict:
        """The design as a flat dict (the store's coordinates)."""
        return asdict(self)


def design_specs(design: Design, settings: SweepSettings = SweepSettings()):
    """Specifications of one design: ``(ring, section, material, model, options)``.

    Raises
    ------
    ValueError
        For designs the package rejects (the message names the value and the allowed
        range), including the symmetric rod model for rings without two mirror axes.
    """
    R0 = settings.R0
    rc = design.corner_ratio * R0
    if not (design.aspect >= 1.0):
        raise ValueError(f"aspect ratio h/t {design.aspect!r} is outside the allowed range [1, inf) "
                         "(the height h is the long side of the section)")
    section = Section(thickness=settings.thickness, height=design.aspect * settings.thickness)
    material = Material(settings.youngs_modulus, design.nu)
    if design.layers == 1:
        ring = PolygonRing(design.sides, design.curvature, R0, rc, settings.size)
    elif design.layers > 1:
        ring = CoiledPolygonRing(design.sides, design.layers, design.curvature, R0, rc, settings.size,
                                 layer_offset=section.height)
        ring.loading_points  # noqa: B018  (raises for layer counts without a default loading)
    else:
        raise ValueError(f"layers {design.layers} is outside the allowed range (integers >= 1)")
    model = Model(design.model)
    if model is Model.ROD:
        from .rod import RodOptions

        if not ring.has_double_mirror_symmetry:
            raise ValueError(f"{ring.description}: the symmetric rod model needs two mirror axes through "
                             "opposite loading corners (even n, one layer); use model 'der' (full ring)")
        options = RodOptions()
    else:
        from .der import DEROptions

        options = DEROptions(nodes=settings.der_nodes_per_layer * design.layers,
                             max_edge_turning=settings.der_max_edge_turning, stability=settings.der_stability)
    return ring, section, material, model, options


def design_key(design: Design, settings: SweepSettings = SweepSettings()) -> str:
    """The journal key of a design: :func:`ringfold.io.spec_key` of its physical specs.

    Content-addressed: two sweeps (or two spellings of the same design) share the key when
    they fold the same ring with the same section, material, model, options and summary
    mode. Rejected designs are keyed by their parameters.
    """
    from .io import spec_key

    tag = f"summary={settings.summary.value}/{SUMMARY_REVISION}"
    try:
        return spec_key(*design_specs(design, settings), tag)
    except ValueError:
        return spec_key("invalid", design, settings, tag)


# --- parameter spaces ------------------------------------------------------------------

def parse_axis(text: str) -> dict | list:
    """An axis from its command-line spelling.

    ``"-1.8,0,2"`` (values), ``"-2:3:50"`` (50 points from -2 to 3, ends included),
    ``"admissible:50"`` (50 points strictly inside each polygon's admissible curvature
    range, see :class:`GridSpace`), ``"rod,der"`` (words). Returns the file form of the
    axis (a list, or ``{"linspace": [start, stop, count]}`` / ``{"admissible": count}``).
    """
    text = text.strip()
    if text.startswith("admissible:"):
        return {"admissible": int(text.split(":", 1)[1])}
    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise ValueError(f"axis {text!r}: a range is START:STOP:COUNT")
        return {"linspace": [float(parts[0]), float(parts[1]), int(parts[2])]}
    out = []
    for item in text.split(","):
        item = item.strip()
        try:
            value = float(item)
            out.append(int(value) if value.is_integer() and "." not in item and "e" not in item.lower() else value)
        except ValueError:
            out.append(item)
    return out


def _axis_values(name: str, spec) -> tuple:
    if isinstance(spec, Mapping):
        if set(spec) == {"linspace"}:
            start, stop, count = spec["linspace"]
            if int(count) < 1:
                raise ValueError(f"axis {name}: linspace count must be >= 1, got {count}")
            return tuple(float(v) for v in np.linspace(float(start), float(stop), int(count)))
        if set(spec) == {"admissible"}:
            raise ValueError(f"axis {name}: 'admissible' applies to the curvature axis only")
        raise ValueError(f"axis {name}: expected a list, {{'linspace': [start, stop, count]}} or "
                         f"{{'admissible': count}}, got {spec!r}")
    if isinstance(spec, (str, bytes)) or not isinstance(spec, Iterable):
        spec = [spec]
    values = tuple(spec)
    if not values:
        raise ValueError(f"axis {name} has no values")
    return values


def _interior_fractions(count: int) -> tuple[float, ...]:
    """``count`` points strictly inside [0, 1], evenly spaced (the cusps are excluded)."""
    if int(count) < 1:
        raise ValueError(f"admissible count must be >= 1, got {count}")
    return tuple(float(v) for v in np.linspace(0.0, 1.0, int(count) + 2)[1:-1])


def _check_names(names: Iterable[str]) -> None:
    unknown = [n for n in names if n not in DESIGN_PARAMETERS]
    if unknown:
        raise ValueError(f"unknown design parameters {unknown}; allowed: {list(DESIGN_PARAMETERS)}")


def _resolve(params: Mapping, settings: SweepSettings) -> Design:
    """A design from parameter values; a curvature fraction becomes the curvature."""
    p = dict(_DEFAULTS)
    p.update({k: v for k, v in params.items() if k != "curvature_fraction"})
    frac = params.get("curvature_fraction")
    if frac is not None:
        if "curvature" in params:
            raise ValueError("give either curvature or curvature_fraction, not both")
        low, high = admissible_curvature_range(int(p["sides"]), settings.size)
        p["curvature"] = low + float(frac) * (high - low)
        p["curvature_fraction"] = float(frac)
    return Design(**p)


@dataclass(frozen=True)
class GridSpace:
    """The Cartesian product of parameter axes (the last axis varies fastest).

    Parameters
    ----------
    axes
        ``{name: values}`` in order; values are a list, ``{"linspace": [start, stop,
        count]}``, or for ``curvature`` ``{"admissible": count}``: ``count`` points strictly
        inside the polygon's admissible range, as fractions of it (so a grid over ``sides``
        and curvature follows each polygon's own range).
    fixed
        Parameters held at one value (defaults: hexagon, one layer, ``c = 0``,
        ``rc/R0 = 0.025``, ``h/t = 4``, ``nu = 0.3``, rod model).
    """

    axes: Mapping[str, Any]
    fixed: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        axes = {}
        for name, spec in dict(self.axes).items():
            if name == "curvature" and isinstance(spec, Mapping) and set(spec) == {"admissible"}:
                axes["curvature_fraction"] = _interior_fractions(spec["admissible"])
            else:
                axes[name] = _axis_values(name, spec)
        _check_names(list(axes) + list(self.fixed))
        both = set(axes) & set(self.fixed)
        if both:
            raise ValueError(f"parameters {sorted(both)} are both varied and fixed")
        object.__setattr__(self, "axes", axes)
        object.__setattr__(self, "fixed", dict(self.fixed))

    def __hash__(self) -> int:
        return hash(json.dumps(self.to_dict(), sort_keys=True))

    @property
    def varied(self) -> tuple[str, ...]:
        """Names of the axes with more than one value."""
        return tuple(k for k, v in self.axes.items() if len(v) > 1)

    def designs(self, settings: SweepSettings = SweepSettings()) -> list[Design]:
        names = list(self.axes)
        return [_resolve({**self.fixed, **dict(zip(names, combo))}, settings)
                for combo in itertools.product(*self.axes.values())]

    def to_dict(self) -> dict:
        return {"grid": {k: list(v) for k, v in self.axes.items()}, "fixed": dict(self.fixed)}


@dataclass(frozen=True)
class RandomSpace:
    """A seeded random sample of the design space.

    Parameters
    ----------
    samples
        Number of designs.
    seed
        Seed of :func:`numpy.random.default_rng` (same seed, same designs).
    ranges
        ``{name: (low, high)}``: uniform over the interval (integers for ``sides`` and
        ``layers``: uniform over ``low..high``). For ``curvature_fraction`` the interval
        is a part of ``[0, 1]``.
    choices
        ``{name: values}``: uniform over the listed values (e.g. ``model``).
    fixed
        Parameters held at one value.
    """

    samples: int
    seed: int = 0
    ranges: Mapping[str, Sequence[float]] = field(default_factory=dict)
    choices: Mapping[str, Sequence[Any]] = field(default_factory=dict)
    fixed: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if isinstance(self.samples, bool) or int(self.samples) < 1:
            raise ValueError(f"samples must be an integer >= 1, got {self.samples!r}")
        object.__setattr__(self, "samples", int(self.samples))
        object.__setattr__(self, "seed", int(self.seed))
        ranges = {}
        for name, lohi in dict(self.ranges).items():
            lo, hi = (float(v) for v in lohi)
            if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                raise ValueError(f"range of {name} must be finite with low <= high, got {lohi!r}")
            ranges[name] = (lo, hi)
        choices = {k: tuple(v) for k, v in dict(self.choices).items()}
        for k, v in choices.items():
            if not v:
                raise ValueError(f"choices of {k} are empty")
        names = list(ranges) + list(choices) + list(self.fixed)
        _check_names(names)
        if len(set(names)) != len(names):
            raise ValueError(f"a parameter appears more than once among ranges, choices and fixed: {names}")
        object.__setattr__(self, "ranges", ranges)
        object.__setattr__(self, "choices", choices)
        object.__setattr__(self, "fixed", dict(self.fixed))

    def __hash__(self) -> int:
        return hash(json.dumps(self.to_dict(), sort_keys=True))

    @property
    def varied(self) -> tuple[str, ...]:
        return tuple(list(self.ranges) + list(self.choices))

    def designs(self, settings: SweepSettings = SweepSettings()) -> list[Design]:
        rng = np.random.default_rng(self.seed)
        columns = {}
        for name, (lo, hi) in self.ranges.items():
            if name in ("sides", "layers"):
                columns[name] = [int(v) for v in rng.integers(int(lo), int(hi), size=self.samples, endpoint=True)]
            else:
                columns[name] = [float(v) for v in rng.uniform(lo, hi, size=self.samples)]
        for name, values in self.choices.items():
            idx = rng.integers(0, len(values), size=self.samples)
            columns[name] = [values[i] for i in idx]
        return [_resolve({**self.fixed, **{k: v[i] for k, v in columns.items()}}, settings)
                for i in range(self.samples)]

    def to_dict(self) -> dict:
        return {"random": {"samples": self.samples, "seed": self.seed,
                           **{k: {"uniform": list(v)} for k, v in self.ranges.items()},
                           **{k: list(v) for k, v in self.choices.items()}},
                "fixed": dict(self.fixed)}


def space_from_dict(data: Mapping) -> tuple[GridSpace | RandomSpace, SweepSettings]:
    """A space and its settings from the file form.

    Grid::

        {"grid": {"sides": [6], "curvature": {"admissible": 50}, "model": ["rod"]},
         "fixed": {"aspect": 4}, "settings": {"der_nodes_per_layer": 120}}

    Random (``{"uniform": [low, high]}`` for intervals, lists for choices)::

        {"random": {"samples": 200, "seed": 1, "sides": [4, 6, 8],
                    "curvature_fraction": {"uniform": [0.02, 0.98]}, "aspect": {"uniform": [2, 8]}}}
    """
    known = {"grid", "random", "fixed", "settings"}
    unknown = set(data) - known
    if unknown:
        raise ValueError(f"unknown sweep file keys {sorted(unknown)}; allowed: {sorted(known)}")
    if ("grid" in data) == ("random" in data):
        raise ValueError("a sweep file needs exactly one of 'grid' and 'random'")
    settings = SweepSettings.from_dict(data.get("settings", {}))
    fixed = dict(data.get("fixed", {}))
    if "grid" in data:
        return GridSpace(dict(data["grid"]), fixed), settings
    spec = dict(data["random"])
    samples = spec.pop("samples", None)
    if samples is None:
        raise ValueError("a random sweep needs 'samples'")
    seed = spec.pop("seed", 0)
    ranges, choices = {}, {}
    for name, value in spec.items():
        if isinstance(value, Mapping):
            if set(value) != {"uniform"}:
                raise ValueError(f"random axis {name}: expected {{'uniform': [low, high]}} or a list, got {value!r}")
            ranges[name] = value["uniform"]
        else:
            choices[name] = _axis_values(name, value)
    return RandomSpace(samples, seed, ranges, choices, fixed), settings


def space_from_file(path: str | Path) -> tuple[GridSpace | RandomSpace, SweepSettings]:
    """Read :func:`space_from_dict`'s form from a ``.json`` or ``.toml`` file."""
    path = Path(path)
    if path.suffix.lower() == ".toml":
        import tomllib

        data = tomllib.loads(path.read_text())
    else:
        data = json.loads(path.read_text())
    return space_from_dict(data)


# --- one design ------------------------------------------------------------------------

def folded_side_curvature(result, index: int = -1) -> tuple[float, float, float]:
    """Side curvature at path point ``index``: ``(mean, max - min, max |k1| / (4 pi R0 / L_ring))``.

    Of ``k1 R0`` on the side nodes (joints excluded), signed; the third entry is
    :func:`ringfold.analysis.summarize`'s ``side_curvature_ratio``. NaNs for rings
    without sides or an empty path.
    """
    mask = result.nodes_of_kind(SegmentKind.SIDE)
    if not mask.any() or len(result.path) == 0:
        return math.nan, math.nan, math.nan
    k1 = result.curvature_bar[index][mask, 0]
    offset = 4.0 * math.pi / result.ring_length_bar
    return float(np.mean(k1)), float(np.max(k1) - np.min(k1)), float(np.max(np.abs(k1)) / offset)


def fast_summary(result, outline_subdivisions: int = 1) -> dict:
    """The fields of :func:`ringfold.analysis.summarize` (as in ``to_dict()``), faster.

    ``summarize`` with the packing ratio's outline made of ``outline_subdivisions``
    pieces per node interval (1: the nodes themselves, second-order accurate; ``summarize``
    uses :data:`ringfold.analysis.OUTLINE_SUBDIVISIONS` = 4).
    """
    return _flat_summary(result, outline_subdivisions)


def _flat_summary(result, outline_subdivisions: int) -> dict:
    from .analysis import summarize

    d = summarize(result, outline_subdivisions=outline_subdivisions).to_dict()
    extra = d.pop("extra", {})
    out = {k: d[k] for k in _SUMMARY_KEYS if k in d}
    for k in ("side_curvature_ratio", "planarity", "turning_number"):
        out[k] = extra.get(k, math.nan)
    return out


def _full_summary(result) -> dict:
    from .analysis import OUTLINE_SUBDIVISIONS

    return _flat_summary(result, OUTLINE_SUBDIVISIONS)


_SUMMARY_KEYS = ("status", "message", "wall_seconds", "peak_moment", "theta_at_peak", "energy_at_pi",
                 "energy_at_pi_force_free", "moment_at_end", "theta_end", "zero_crossings", "stable_states",
                 "energy_barrier", "bistable", "state", "loops", "packing_ratio", "straight_sides",
                 "self_intersecting", "path_points", "max_residual", "max_frame_error", "alpha", "beta")


def evaluate_design(design: Design, settings: SweepSettings = SweepSettings()) -> dict:
    """Fold one design and return its record (never raises for a bad design).

    Returns
    -------
    dict
        The summary fields of :data:`STORE_FIELDS` (``status``, ``message``, the SPEC 4
        quantities, ``side_curvature_bar``: the signed mean of ``k1 R0`` on the sides at
        the end of the path, ``force_free_side_curvature_bar = c + 4 pi R0 / L_ring``: its
        value in the force-free three-loop state of SPEC 6, ``ring_length_bar``,
        ``summary_seconds``). Designs the package rejects have ``status = "invalid"``,
        exceptions during the fold ``status = "error"``; ``message`` says why.
    """
    from .fold import fold

    try:
        ring, section, material, model, options = design_specs(design, settings)
    except ValueError as exc:
        return {"status": "invalid", "message": str(exc)}
    record: dict[str, Any] = {"ring_length_bar": ring.length / ring.R0,
                              "force_free_side_curvature_bar": design.curvature + 4.0 * math.pi * ring.R0 / ring.length}
    try:
        result = fold(ring, section, material, model=model, options=options)
        t0 = time.perf_counter()
        if settings.summary is SummaryMode.FULL:
            record.update(_full_summary(result))
        else:
            record.update(fast_summary(result))
        mean, spread, _ = folded_side_curvature(result)
        record["side_curvature_bar"] = mean
        record["side_curvature_spread"] = spread
        record["summary_seconds"] = time.perf_counter() - t0
    except Exception as exc:  # a crash of one design must not stop the sweep  # noqa: BLE001
        return {**record, "status": "error", "message": f"{type(exc).__name__}: {exc}"}
    return record


# --- the store -------------------------------------------------------------------------

#: Stored per design: name -> (dtype, fill value, description). Lists (zero crossings,
#: stable states) are stored padded with NaN along their own dimension.
STORE_FIELDS: dict[str, tuple[str, Any, str]] = {
    "status": ("str", "", "completed | failed (path stopped early) | invalid (design rejected) | error"),
    "message": ("str", "", "why the path ended, or why the design failed"),
    "state": ("str", "", "foldable | inverts | unfoldable | unknown (SPEC 4)"),
    "peak_moment": ("f8", math.nan, "M_bar = M R0 / GJ at the snapping point"),
    "theta_at_peak": ("f8", math.nan, "rad"),
    "energy_at_pi": ("f8", math.nan, "U_bar = U R0 / GJ at theta = pi"),
    "energy_at_pi_force_free": ("f8", math.nan, "8 pi^2 alpha R0 / L_ring (SPEC 6)"),
    "energy_barrier": ("f8", math.nan, "U_bar at the highest unstable unloaded equilibrium"),
    "moment_at_end": ("f8", math.nan, "M_bar at the end of the path"),
    "theta_end": ("f8", math.nan, "rad"),
    "bistable": ("bool", False, "two stable unloaded states along the path"),
    "loops": ("i4", -1, "loops of the folded shape (|turning number|)"),
    "packing_ratio": ("f8", math.nan, "filled area of the folded shape / deployed area"),
    "straight_sides": ("bool", False, "folded side curvature below 10 % of 4 pi / L_ring"),
    "self_intersecting": ("bool", False, "the folded strip passes through itself"),
    "side_curvature_ratio": ("f8", math.nan, "max |k1| on the sides at the end / (4 pi R0 / L_ring)"),
    "side_curvature_bar": ("f8", math.nan, "signed mean k1 R0 on the sides at the end of the path"),
    "side_curvature_spread": ("f8", math.nan, "max - min of k1 R0 on the sides at the end"),
    "force_free_side_curvature_bar": ("f8", math.nan, "c + 4 pi R0 / L_ring: side k1 R0 in the force-free 3-loop state"),
    "ring_length_bar": ("f8", math.nan, "L_ring / R0"),
    "turning_number": ("f8", math.nan, "turning number of the folded outline"),
    "planarity": ("f8", math.nan, "RMS out-of-plane distance / RMS radius of the folded shape"),
    "path_points": ("i4", 0, "accepted continuation points"),
    "max_residual": ("f8", math.nan, "largest Newton residual along the path"),
    "max_frame_error": ("f8", math.nan, "largest frame orthonormality error along the path"),
    "alpha": ("f8", math.nan, "EI1 / GJ"),
    "beta": ("f8", math.nan, "EI2 / GJ"),
    "wall_seconds": ("f8", math.nan, "s, the fold alone (provenance, varies run to run)"),
    "summary_seconds": ("f8", math.nan, "s, the summary alone (provenance)"),
}
_LIST_FIELDS = {"zero_crossings": "crossing", "stable_states": "stable"}


def parts_folder(store: str | Path) -> Path:
    """The journal folder ``<store>.parts`` of a store path."""
    store = Path(store)
    return store.with_name(store.name + ".parts")


def _clean(value):
    """JSON-ready values (NaN written as null, read back as NaN by ``_restore``)."""
    from .io import json_ready

    return json_ready(value)


def _restore(record: dict) -> dict:
    out = {}
    for k, v in record.items():
        if k in STORE_FIELDS and STORE_FIELDS[k][0] == "f8" and v is None:
            v = math.nan
        elif k in _LIST_FIELDS:
            v = [math.nan if x is None else x for x in v]
        out[k] = v
    return out


def _write_atomic(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name + ".", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_part(folder: Path, key: str, design: Design, record: dict) -> Path:
    """Journal one finished design as ``<folder>/<key>.json`` (atomic)."""
    from . import __version__

    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{key}.json"
    doc = {"key": key, "ringfold": __version__, "design": design.parameters(), "record": record}
    _write_atomic(path, json.dumps(_clean(doc), sort_keys=True) + "\n")
    return path


def read_parts(folder: str | Path) -> dict[str, dict]:
    """``{key: record}`` of the journal (unreadable or temporary files are ignored)."""
    folder = Path(folder)
    out = {}
    if not folder.is_dir():
        return out
    for path in sorted(folder.glob("*.json")):
        try:
            doc = json.loads(path.read_text())
        except (OSError, ValueError):
            continue  # a torn file cannot exist (atomic writes), but a foreign one might
        if isinstance(doc, dict) and doc.get("key") == path.stem and isinstance(doc.get("record"), dict):
            out[path.stem] = _restore(doc["record"])
    return out


def _remove_stale_temporaries(folder: Path) -> None:
    for tmp in folder.glob("*.tmp"):
        tmp.unlink(missing_ok=True)


def build_dataset(designs: Sequence[Design], keys: Sequence[str], records: Sequence[dict], attrs: Mapping | None = None):
    """The labelled store: one entry per design along ``design``.

    Coordinates: the design parameters (:data:`DESIGN_PARAMETERS`) and ``key``; data
    variables: :data:`STORE_FIELDS`, plus ``zero_crossings`` and ``stable_states`` padded
    with NaN along ``crossing`` and ``stable``. ``attrs`` (e.g. the space and settings as
    JSON) are stored with it.
    """
    import xarray as xr

    n = len(designs)
    coords = {"design": np.arange(n)}
    params = [d.parameters() for d in designs]
    for name in DESIGN_PARAMETERS:
        values = [p[name] for p in params]
        if name == "model":
            coords[name] = ("design", np.array(values, dtype=object).astype(str))
        elif name in ("sides", "layers"):
            coords[name] = ("design", np.array(values, dtype=np.int32))
        else:
            coords[name] = ("design", np.array(values, dtype=np.float64))
    coords["key"] = ("design", np.array(list(keys), dtype=object).astype(str))
    data = {}
    for name, (dtype, fill, doc) in STORE_FIELDS.items():
        values = [r.get(name, fill) for r in records]
        if dtype == "str":
            arr = np.array([str(v) for v in values], dtype=object).astype(str) if n else np.array([], dtype=str)
        elif dtype == "bool":
            arr = np.array([bool(v) for v in values], dtype=bool)
        elif dtype == "i4":
            arr = np.array([int(v) for v in values], dtype=np.int32)
        else:
            arr = np.array([float(v) for v in values], dtype=np.float64)
        data[name] = ("design", arr, {"description": doc})
    for name, dim in _LIST_FIELDS.items():
        lists = [list(r.get(name, [])) for r in records]
        width = max((len(v) for v in lists), default=0)
        arr = np.full((n, width), np.nan)
        for i, v in enumerate(lists):
            arr[i, :len(v)] = v
        data[name] = (("design", dim), arr, {"description": f"rad, padded with NaN along {dim}"})
    ds = xr.Dataset(data, coords=coords, attrs=dict(attrs or {}))
    ds["ok"] = ("design", ds["status"].values == "completed", {"description": "the fold reached theta_end"})
    return ds


def save_store(ds, path: str | Path) -> Path:
    """Write the store to NetCDF (h5netcdf) atomically: a crash never leaves half a file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name + ".", suffix=".tmp")
    os.close(fd)
    try:
        ds.to_netcdf(tmp, engine="h5netcdf")
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def load_store(path: str | Path):
    """Read a store written by :func:`run_sweep` into memory (the file is closed again)."""
    import xarray as xr

    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return ds.load()


# --- the sweep -------------------------------------------------------------------------

@dataclass(frozen=True)
class SweepOutcome:
    """What :func:`run_sweep` did.

    Attributes
    ----------
    dataset
        The consolidated store (also written to ``store``).
    store
        Its path.
    computed, reused
        Designs folded by this run, and designs found finished in the journal.
    seconds
        Wall time of the evaluation phase (the backend's start-up included).
    """

    dataset: Any
    store: Path
    computed: int
    reused: int
    seconds: float


def run_sweep(space: GridSpace | RandomSpace | Sequence[Design], store: str | Path, *,
              settings: SweepSettings = SweepSettings(), backend: str = "local",
              scheduler: str | None = None, workers: int = 2,
              progress: Callable[[int, int], None] | None = None,
              on_start: Callable[[int, int], None] | None = None) -> SweepOutcome:
    """Evaluate every design not yet journaled, then write the consolidated store.

    Parameters
    ----------
    space
        A space, or an explicit list of designs.
    store
        NetCDF path of the store; the journal is ``<store>.parts/``.
    settings
        :class:`SweepSettings` shared by all designs.
    backend
        ``"local"``: a :class:`distributed.LocalCluster` of ``workers`` single-threaded
        processes on this machine; ``"scheduler"``: the existing cluster at ``scheduler``;
        ``"serial"``: a plain loop in this process (no Dask).
    progress
        Called as ``progress(done, total)`` after each design of this run.
    on_start
        Called once as ``on_start(to_compute, reused)`` before evaluation starts.
    """
    store = Path(store)
    designs = list(space.designs(settings)) if hasattr(space, "designs") else list(space)
    keys = [design_key(d, settings) for d in designs]
    folder = parts_folder(store)
    folder.mkdir(parents=True, exist_ok=True)
    _remove_stale_temporaries(folder)
    done = read_parts(folder)
    todo: dict[str, Design] = {}
    for d, k in zip(designs, keys):
        if k not in done and k not in todo:
            todo[k] = d
    reused = len({k for k in keys if k in done})
    if on_start is not None:
        on_start(len(todo), reused)
    errors: dict[str, dict] = {}
    count = [0]

    def finished(key: str, record: dict) -> None:
        if record.get("status") == "error":
            errors[key] = record  # not journaled: the next run retries it
        else:
            write_part(folder, key, todo[key], record)
            done[key] = _restore(_clean(record))
        count[0] += 1
        if progress is not None:
            progress(count[0], len(todo))

    t0 = time.perf_counter()
    if todo:
        if backend == "serial":
            for key, design in todo.items():
                finished(key, evaluate_design(design, settings))
        elif backend in ("local", "scheduler"):
            from .sweep_backend import evaluate_on_cluster

            evaluate_on_cluster(todo, settings, finished, scheduler=scheduler if backend == "scheduler" else None,
                                workers=workers)
        else:
            raise ValueError(f"backend {backend!r} is not allowed; allowed: 'local', 'scheduler', 'serial'")
    seconds = time.perf_counter() - t0
    records = [done.get(k) or errors.get(k) or {"status": "error", "message": "not evaluated"} for k in keys]
    attrs = {"ringfold_version": _version(), "settings": json.dumps(settings.to_dict(), sort_keys=True)}
    if hasattr(space, "to_dict"):
        attrs["space"] = json.dumps(space.to_dict(), sort_keys=True)
        attrs["varied"] = ",".join(space.varied)
    ds = build_dataset(designs, keys, records, attrs)
    save_store(ds, store)
    return SweepOutcome(ds, store, len(todo), reused, seconds)


def _version() -> str:
    from . import __version__

    return __version__
