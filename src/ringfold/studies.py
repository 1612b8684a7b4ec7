"""Studies: named lists of rings folded with one or two models, run in parallel and cached.

Contract: a :class:`Study` is data (frozen): its rings (:class:`StudyCase`), the section,
material and loading they share, which models fold each ring, and the full-ring mesh.
The source study's cases (SPEC 6 table) are built by :func:`builtin_study`; a user's own
list of rings comes from a TOML or YAML file through :func:`load_study_spec`.
:func:`run_study` (or :func:`run_jobs` for several studies in one pool) folds every
``(ring, model)`` pair that is not already cached under ``<out>/cache/<spec_key>.pkl``,
over a :class:`concurrent.futures.ProcessPoolExecutor`, and returns a :class:`StudyRun`
that says for every fold whether it was loaded, computed or failed. A fold is written
to the cache by the worker as soon as it finishes (atomically), so an interrupted run
loses only the folds in flight and a rerun resumes.

Where a listed curvature of the source study lies outside this package's admissible
range, the package's own limit is used and the case carries a note saying so (as in
:mod:`ringfold.validation`).

What this module does not do: it draws nothing and writes no report
(:mod:`ringfold.report`), and it prints nothing: progress goes to the caller's callback.
"""

from __future__ import annotations

import concurrent.futures
import enum
import math
import multiprocessing
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

from .der import DEROptions
from .fold import fold
from .geometry import (ArcChainRing, CircleRing, CoiledPolygonRing, PolygonRing, Ring, SizeConvention,
                       admissible_curvature_range, eight_ring)
from .io import load_result, save_result, spec_key
from .results import FoldResult, Loading, Model
from .rod import RodOptions
from .section import Material, Section
from .validation import REPORTED_FE, SPEC_SINGLE_LAYER_CASES, clamp_to_admissible

__all__ = [
    "BUILTIN_STUDIES",
    "DEFAULT_NODES_PER_LAYER",
    "DEFAULT_WORKERS",
    "DOUBLE_LAYER_CASES",
    "FoldJob",
    "JobOutcome",
    "JobSource",
    "Study",
    "StudyCase",
    "StudyProgress",
    "StudyRun",
    "StudySpecError",
    "builtin_study",
    "load_study_spec",
    "run_jobs",
    "run_study",
    "study_from_dict",
]

#: Full-ring mesh of the study runs, nodes per layer. Measured on this package's 2-core
#: reference machine: single-layer folds take ~5 s at 160 nodes (8 s at the default 240)
#: and double-layer ones ~25 s at 2 x 160 (40 s at 2 x 240); peak moment and packing ratio
#: change by about 0.1 % between 2 x 120 and 2 x 160 nodes.
DEFAULT_NODES_PER_LAYER = 160

#: Worker processes of a study run (the reference machine has 2 cores).
DEFAULT_WORKERS = 2

#: Curvatures of the source study's double-layer cases (SPEC 6 table).
DOUBLE_LAYER_CASES: dict[int, tuple[float, ...]] = {
    4: (-1.28, -1.0, 0.0, 1.0, 2.0, 2.42),
    6: (-2.1, -2.0, -1.0, 0.0, 2.0, 3.0),
}

#: The studies :func:`builtin_study` knows, with their titles.
BUILTIN_STUDIES: dict[str, str] = {
    "hexagon": "Single-layer hexagonal rings",
    "octagon": "Single-layer octagonal rings",
    "double-square": "Double-layer square rings",
    "double-hexagon": "Double-layer hexagonal rings",
    "eight": "The 8-shaped ring",
}


class StudySpecError(ValueError):
    """A study specification (name or file) that cannot be used; the message says why."""


@dataclass(frozen=True)
class StudyCase:
    """One ring of a study and the models that fold it.

    Parameters
    ----------
    label
        Short, unique name within the study (``"c = -1.8"``); used in tables and figures.
    ring
        The ring specification (SI units).
    models
        The models that fold it, in the order they are reported.
    listed_curvature
        The curvature as the study lists it (before any clamping), or None.
    note
        Why the ring differs from the listed one (e.g. a clamped curvature), or "".
    reported
        Values the source study reports from 3D finite elements (SPEC 6), by quantity
        name (``packing_ratio``, ``loops``, ``straight_sides``); empty when none.
    """

    label: str
    ring: Ring
    models: tuple[Model, ...]
    listed_curvature: float | None = None
    note: str = ""
    reported: Mapping[str, object] = field(default_factory=dict)

    def __post_init__(self) -> None:
        models = tuple(Model(m) for m in self.models)
        if not models:
            raise StudySpecError(f"case {self.label!r}: at least one model is needed")
        if len(set(models)) != len(models):
            raise StudySpecError(f"case {self.label!r}: models {[m.value for m in models]} repeat")
        for m in models:
            if m is Model.FE:
                raise StudySpecError(f"case {self.label!r}: the 'fe' model is not run by studies; allowed: rod, der")
            if m is Model.ROD and not self.ring.has_double_mirror_symmetry:
                raise StudySpecError(f"case {self.label!r}: {self.ring.description} has no two mirror symmetries, "
                                     "so the symmetric rod model cannot fold it; use models = ['der']")
        object.__setattr__(self, "models", models)
        object.__setattr__(self, "reported", dict(self.reported))

    @property
    def curvature(self) -> float | None:
        """The normalized side curvature actually run (None for rings without one)."""
        c = getattr(self.ring, "curvature", None)
        return None if c is None else float(c)

    @property
    def slug(self) -> str:
        """File-name-safe identifier (``c-1.8``, ``c+0`` for labels ``c = ...``, else the label
        with unsafe characters replaced: ``6-gon_c_-1.8``)."""
        if self.listed_curvature is not None and self.label == f"c = {self.listed_curvature:g}":
            return f"c{self.listed_curvature:+g}"
        safe = "".join(ch if ch.isalnum() or ch in "+-." else "_" for ch in self.label)
        while "__" in safe:
            safe = safe.replace("__", "_")
        return safe.strip("_") or "ring"


@dataclass(frozen=True)
class Study:
    """A named list of rings with the section, material, loading and mesh they share.

    Parameters
    ----------
    name
        Identifier (``"hexagon"``); also the default output folder's name.
    title
        Human-readable title of the report.
    cases
        The rings (unique labels).
    section, material, loading
        Shared specifications (SI units); defaults: the source study's specimen, folded
        to ``pi``.
    nodes_per_layer
        Full-ring (``Model.DER``) mesh: nodes per layer of the ring.
    notes
        Free-text remarks shown in the report (e.g. clamped curvatures).
    """

    name: str
    title: str
    cases: tuple[StudyCase, ...]
    section: Section = Section()
    material: Material = Material()
    loading: Loading = Loading()
    nodes_per_layer: int = DEFAULT_NODES_PER_LAYER
    notes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not self.name or any(ch in self.name for ch in "/\\") or self.name in (".", ".."):
            raise StudySpecError(f"study name {self.name!r} is not allowed: use a non-empty name without slashes")
        cases = tuple(self.cases)
        if not cases:
            raise StudySpecError(f"study {self.name!r} has no rings")
        labels = [c.label for c in cases]
        dupes = sorted({x for x in labels if labels.count(x) > 1})
        if dupes:
            raise StudySpecError(f"study {self.name!r}: case labels {dupes} repeat; labels must be unique")
        slugs = [c.slug for c in cases]
        if len(set(slugs)) != len(slugs):
            raise StudySpecError(f"study {self.name!r}: two cases map to the same file name ({slugs})")
        if isinstance(self.nodes_per_layer, bool) or int(self.nodes_per_layer) < 12:
            raise StudySpecError(f"nodes_per_layer {self.nodes_per_layer!r} is not allowed: it must be an integer >= 12")
        object.__setattr__(self, "cases", cases)
        object.__setattr__(self, "nodes_per_layer", int(self.nodes_per_layer))
        object.__setattr__(self, "notes", tuple(self.notes))

    @property
    def all_notes(self) -> tuple[str, ...]:
        """The study's notes followed by every case's note (``"label: note"``)."""
        return self.notes + tuple(f"{c.label}: {c.note}" for c in self.cases if c.note)

    @property
    def models(self) -> tuple[Model, ...]:
        """Every model used by some case, in first-use order."""
        out: list[Model] = []
        for c in self.cases:
            out += [m for m in c.models if m not in out]
        return tuple(out)

    def options(self, model: Model, ring: Ring):
        """The discretization options a study uses for ``model`` on ``ring``."""
        if model is Model.ROD:
            return RodOptions()
        if model is Model.DER:
            return DEROptions(nodes=self.nodes_per_layer * ring.layers)
        raise StudySpecError(f"model {model.value!r} is not run by studies")

    def jobs(self) -> tuple["FoldJob", ...]:
        """Every ``(case, model)`` fold of the study."""
        return tuple(FoldJob(self.name, case.label, case.ring, self.section, self.material, self.loading, m,
                             self.options(m, case.ring))
                     for case in self.cases for m in case.models)

    def case(self, label: str) -> StudyCase:
        for c in self.cases:
            if c.label == label:
                return c
        raise KeyError(f"study {self.name!r} has no case {label!r}; cases: {[c.label for c in self.cases]}")

    def reduced(self, labels: Sequence[str] | None = None, *, nodes_per_layer: int | None = None,
                models: Sequence[Model] | None = None) -> "Study":
        """A copy with only the cases ``labels``, another mesh and/or fewer models.

        ``models`` keeps, in every case, only the models listed (cases left without a
        model are dropped).
        """
        cases = self.cases if labels is None else tuple(self.case(lb) for lb in labels)
        if models is not None:
            keep = {Model(m) for m in models}
            cases = tuple(replace(c, models=tuple(m for m in c.models if m in keep)) for c in cases
                          if any(m in keep for m in c.models))
        return replace(self, cases=cases, nodes_per_layer=nodes_per_layer or self.nodes_per_layer)


@dataclass(frozen=True)
class FoldJob:
    """One fold to run: everything :func:`ringfold.fold` needs, and where it belongs."""

    study: str
    case: str
    ring: Ring
    section: Section
    material: Material
    loading: Loading
    model: Model
    options: object

    @property
    def key(self) -> str:
        """Cache key (:func:`ringfold.io.spec_key` of every input of the fold)."""
        return spec_key(self.ring, self.section, self.material, self.loading, self.model, self.options)

    @property
    def label(self) -> str:
        return f"{self.study}: {self.case} ({self.model.value})"

    @property
    def cost(self) -> float:
        """Rough relative cost, to start the longest folds first (measured ratios)."""
        if self.model is Model.DER:
            n = self.options.node_count(self.ring)
            return 5.0 * (n / 160.0) ** 1.3 * (1.5 if self.ring.layers > 1 else 1.0)
        return 0.1

    def run(self) -> FoldResult:
        return fold(self.ring, self.section, self.material, loading=self.loading, model=self.model,
                    options=self.options)


class JobSource(enum.Enum):
    """Where the result of a fold came from in a run."""

    CACHE = "cache"        # loaded from <out>/cache
    COMPUTED = "computed"  # folded in this run (and cached)
    FAILED = "failed"      # the fold raised; no result


@dataclass(frozen=True)
class JobOutcome:
    """What happened to one :class:`FoldJob` in a run."""

    job: FoldJob
    source: JobSource
    result: FoldResult | None
    seconds: float           # wall time of the fold (0 for cached ones)
    cache_path: Path
    error: str = ""


@dataclass(frozen=True)
class StudyProgress:
    """Reported to the progress callback after every finished job."""

    done: int
    total: int
    outcome: JobOutcome


@dataclass(frozen=True)
class StudyRun:
    """The folds of one study after a run."""

    study: Study
    outcomes: tuple[JobOutcome, ...]
    wall_seconds: float

    def outcome(self, case: str, model: Model) -> JobOutcome | None:
        model = Model(model)
        for o in self.outcomes:
            if o.job.case == case and o.job.model is model:
                return o
        return None

    def result(self, case: str, model: Model) -> FoldResult | None:
        """The fold of ``case`` with ``model``, or None if it failed or was not run."""
        o = self.outcome(case, model)
        return None if o is None else o.result

    def results(self, case: str) -> dict[Model, FoldResult]:
        """Every available fold of ``case``, by model, in the case's model order."""
        out = {}
        for m in self.study.case(case).models:
            r = self.result(case, m)
            if r is not None:
                out[m] = r
        return out

    def count(self, source: JobSource) -> int:
        return sum(1 for o in self.outcomes if o.source is source)


# --- running ---------------------------------------------------------------------------

def _cache_file(cache_dir: Path, job: FoldJob) -> Path:
    return cache_dir / f"{job.key}.pkl"


def _try_load(path: Path) -> FoldResult | None:
    """The cached result, or None when missing or unreadable (an unreadable file is recomputed)."""
    if not path.is_file():
        return None
    try:
        return load_result(path)
    except Exception:  # noqa: BLE001 - a truncated or foreign file is a cache miss, not an error
        return None


def _compute(job: FoldJob, path: Path) -> tuple[FoldResult | None, float, str]:
    """Fold ``job`` and cache it; runs in a worker process (or in-process for one worker)."""
    start = time.perf_counter()
    try:
        result = job.run()
    except Exception as exc:  # noqa: BLE001 - one failed ring must not stop the study
        last = traceback.format_exception_only(type(exc), exc)[-1].strip()
        return None, time.perf_counter() - start, last
    save_result(result, path)
    return result, time.perf_counter() - start, ""


def run_jobs(jobs: Sequence[tuple[FoldJob, Path]], *, workers: int = DEFAULT_WORKERS,
             progress: Callable[[StudyProgress], None] | None = None) -> list[JobOutcome]:
    """Fold every job not cached yet; jobs are ``(FoldJob, cache_dir)`` pairs.

    Cached jobs are loaded first (and reported); the others run longest first, on
    ``workers`` processes (``workers <= 1``: one by one in this process, which is what
    tests that count calls of :func:`ringfold.fold` need). Each finished fold is cached
    by the process that computed it before it is reported.

    Returns
    -------
    list of JobOutcome
        In the order of ``jobs``.
    """
    total = len(jobs)
    outcomes: list[JobOutcome | None] = [None] * total
    done = 0

    def report(i: int, outcome: JobOutcome) -> None:
        nonlocal done
        outcomes[i] = outcome
        done += 1
        if progress is not None:
            progress(StudyProgress(done, total, outcome))

    pending = []
    for i, (job, cache_dir) in enumerate(jobs):
        path = _cache_file(Path(cache_dir), job)
        cached = _try_load(path)
        if cached is not None:
            report(i, JobOutcome(job, JobSource.CACHE, cached, 0.0, path))
        else:
            pending.append((i, job, path))
    pending.sort(key=lambda item: -item[1].cost)

    def finished(i, job, path, result, seconds, error):
        source = JobSource.COMPUTED if result is not None else JobSource.FAILED
        report(i, JobOutcome(job, source, result, seconds, path, error))

    if pending and workers <= 1:
        for i, job, path in pending:
            finished(i, job, path, *_compute(job, path))
    elif pending:
        # spawn: workers start clean (no inherited threads, locks or matplotlib state)
        context = multiprocessing.get_context("spawn")
        with concurrent.futures.ProcessPoolExecutor(max_workers=min(workers, len(pending)),
                                                    mp_context=context) as pool:
            futures = {pool.submit(_compute, job, path): (i, job, path) for i, job, path in pending}
            try:
                for future in concurrent.futures.as_completed(futures):
                    i, job, path = futures[future]
                    try:
                        value = future.result()
                    except Exception as exc:  # noqa: BLE001 - e.g. a worker killed by the OS
                        value = (None, 0.0, f"{type(exc).__name__}: {exc}")
                    finished(i, job, path, *value)
            except BaseException:
                # interrupted: drop what has not started; finished folds are already cached
                pool.shutdown(wait=False, cancel_futures=True)
                raise
    return [o for o in outcomes if o is not None]


def run_study(study: Study, out: str | Path, *, workers: int = DEFAULT_WORKERS,
              progress: Callable[[StudyProgress], None] | None = None) -> StudyRun:
    """Fold every ring of ``study`` with its models, caching under ``<out>/cache``.

    Parameters
    ----------
    study
        The study.
    out
        The study's output folder; folds are cached in ``out / "cache"``.
    workers
        Worker processes (``<= 1``: in this process).
    progress
        Called after every finished fold with a :class:`StudyProgress`.

    Returns
    -------
    StudyRun
    """
    return run_studies([(study, Path(out))], workers=workers, progress=progress)[0]


def run_studies(studies: Sequence[tuple[Study, Path]], *, workers: int = DEFAULT_WORKERS,
                progress: Callable[[StudyProgress], None] | None = None) -> list[StudyRun]:
    """:func:`run_study` for several studies in one pool (better use of the cores)."""
    start = time.perf_counter()
    jobs, owner = [], []
    for k, (study, out) in enumerate(studies):
        for job in study.jobs():
            jobs.append((job, Path(out) / "cache"))
            owner.append(k)
    outcomes = run_jobs(jobs, workers=workers, progress=progress)
    wall = time.perf_counter() - start
    return [StudyRun(study, tuple(o for o, k2 in zip(outcomes, owner) if k2 == k), wall)
            for k, (study, _) in enumerate(studies)]


# --- the source study's cases (SPEC 6) ------------------------------------------------------

def _polygon_cases(sides: int, curvatures: Sequence[float], layers: int, models: tuple[Model, ...],
                   section: Section, size: SizeConvention) -> tuple[StudyCase, ...]:
    cases = []
    for listed in curvatures:
        c, note = clamp_to_admissible(sides, listed, size)
        if layers == 1:
            ring: Ring = PolygonRing(sides, c, size=size)
        else:
            ring = CoiledPolygonRing(sides, layers, c, size=size, layer_offset=section.height)
        reported = REPORTED_FE.get((sides, listed), {}) if layers == 1 else {}
        label = f"c = {listed:g}"
        if note:
            low, high = admissible_curvature_range(sides, size)
            note += f" (admissible range under the '{size.value}' size convention: [{low:.4f}, {high:.4f}])"
        cases.append(StudyCase(label, ring, models, listed, note, reported))
    return tuple(cases)


def builtin_study(name: str, *, nodes_per_layer: int = DEFAULT_NODES_PER_LAYER) -> Study:
    """One of the source study's studies (SPEC 6 table), by name.

    ``hexagon`` and ``octagon``: single-layer rings, folded with the rod and the
    full-ring model; ``double-square`` and ``double-hexagon``: double-layer rings, full-ring
    model only; ``eight``: the 8-shaped ring, both models.

    Raises
    ------
    StudySpecError
        For an unknown name (the message lists the allowed ones).
    """
    section, size = Section(), SizeConvention.SOURCE
    both = (Model.ROD, Model.DER)
    notes: tuple[str, ...] = ()
    if name == "hexagon":
        cases = _polygon_cases(6, SPEC_SINGLE_LAYER_CASES[6], 1, both, section, size)
    elif name == "octagon":
        cases = _polygon_cases(8, SPEC_SINGLE_LAYER_CASES[8], 1, both, section, size)
    elif name in ("double-square", "double-hexagon"):
        sides = 4 if name == "double-square" else 6
        cases = _polygon_cases(sides, DOUBLE_LAYER_CASES[sides], 2, (Model.DER,), section, size)
        notes = (f"double-layer rings: one rod running twice round the {sides}-gon, layers {1e3 * section.height:g} mm "
                 "apart out of plane at the loading corner; loaded at corner A of both layers, turning in opposite "
                 "senses (SPEC 2); the symmetric rod model does not apply",)
    elif name == "eight":
        ring = eight_ring()
        cases = (StudyCase("8-shaped ring", ring, both),)
        notes = (f"{ring.description}: two circular lobes joined by concave waists, loaded at the waists "
                 "(designed to fold into one straight-line loop, SPEC 6)",)
    else:
        raise StudySpecError(f"unknown study {name!r}; allowed: {', '.join([*BUILTIN_STUDIES, 'all'])}")
    return Study(name, BUILTIN_STUDIES[name], cases, section=section, nodes_per_layer=nodes_per_layer, notes=notes)


# --- user studies from TOML / YAML ----------------------------------------------------

_MM = 1e-3
_GPA = 1e9

_TOP_KEYS = {"name", "title", "models", "nodes_per_layer", "section", "material", "theta_end", "rings",
             "clamp_curvatures", "notes"}
_RING_KEYS = {"polygon", "curvatures", "curvature", "layers", "size", "R0", "corner_radius", "circle", "eight",
              "chain", "models", "label", "layer_offset", "waist_ratio"}


def _check_keys(where: str, data: Mapping, allowed: set[str]) -> None:
    if not isinstance(data, Mapping):
        raise StudySpecError(f"{where}: expected a table (mapping), got {type(data).__name__}")
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise StudySpecError(f"{where}: unknown keys {unknown}; allowed: {sorted(allowed)}")


def _number(where: str, value, *, positive: bool = True) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or (positive and value <= 0):
        raise StudySpecError(f"{where} = {value!r} is not allowed: it must be a {'positive ' if positive else ''}number")
    return float(value)


def _models(where: str, value, default: tuple[Model, ...] | None) -> tuple[Model, ...] | None:
    if value is None:
        return default
    if isinstance(value, str):
        value = [value]
    try:
        return tuple(Model(v) for v in value)
    except (ValueError, TypeError):
        raise StudySpecError(f"{where}: models {value!r} are not allowed; allowed: 'rod', 'der'") from None


def _ring_entries(k: int, entry: Mapping, base: Path | None, section: Section, clamp: bool):
    """``(label, ring, listed_curvature, note)`` for one ``[[rings]]`` entry."""
    where = f"rings[{k}]"
    _check_keys(where, entry, _RING_KEYS)
    kinds = [key for key in ("polygon", "circle", "eight", "chain") if entry.get(key) not in (None, False)]
    if len(kinds) != 1:
        raise StudySpecError(f"{where}: give exactly one of 'polygon', 'circle', 'eight', 'chain' (got {kinds})")
    kind = kinds[0]
    R0 = _number(f"{where}.R0", entry.get("R0", 200.0)) * _MM
    layers = entry.get("layers", 1)
    if isinstance(layers, bool) or not isinstance(layers, int) or layers < 1:
        raise StudySpecError(f"{where}.layers = {layers!r} is not allowed: it must be an integer >= 1")
    offset = _number(f"{where}.layer_offset", entry.get("layer_offset", section.height / _MM)) * _MM
    label = entry.get("label")
    try:
        if kind == "polygon":
            sides = entry["polygon"]
            if isinstance(sides, bool) or not isinstance(sides, int) or sides < 3:
                raise StudySpecError(f"{where}.polygon = {sides!r} is not allowed: it must be an integer >= 3")
            if "curvature" in entry and "curvatures" in entry:
                raise StudySpecError(f"{where}: give 'curvature' or 'curvatures', not both")
            curvatures = entry.get("curvatures", [entry.get("curvature", 0.0)])
            if isinstance(curvatures, (int, float)):
                curvatures = [curvatures]
            size = SizeConvention(entry.get("size", "source"))
            rc = _number(f"{where}.corner_radius", entry.get("corner_radius", 5.0)) * _MM
            out = []
            for listed in curvatures:
                listed = _number(f"{where}.curvatures", listed, positive=False)
                c, note = clamp_to_admissible(sides, listed, size) if clamp else (listed, "")
                prefix = (f"{layers}-layer " if layers > 1 else "") + f"{sides}-gon "
                name = label or prefix + f"c = {listed:g}"
                if label and len(curvatures) > 1:
                    name = f"{label} c = {listed:g}"
                if layers == 1:
                    ring = PolygonRing(sides, c, R0=R0, corner_radius=rc, size=size)
                else:
                    ring = CoiledPolygonRing(sides, layers, c, R0=R0, corner_radius=rc, size=size, layer_offset=offset)
                out.append((name, ring, listed, note))
            return out
        if kind == "circle":
            ring = CircleRing(R0=R0, layers=layers, layer_offset=offset)
            return [(label or ring.description, ring, None, "")]
        if kind == "eight":
            ring = eight_ring(R0=R0, waist_ratio=_number(f"{where}.waist_ratio", entry.get("waist_ratio", 0.2)))
            return [(label or "8-shaped ring", ring, None, "")]
        chain = entry["chain"]
        if isinstance(chain, str):
            path = Path(chain) if base is None or Path(chain).is_absolute() else base / chain
            ring = ArcChainRing.from_file(path)
        else:
            ring = ArcChainRing.from_dict(dict(chain))
        return [(label or ring.name, ring, None, "")]
    except StudySpecError:
        raise
    except (ValueError, KeyError, TypeError, OSError) as exc:
        raise StudySpecError(f"{where}: {exc}") from None


def study_from_dict(data: Mapping, *, base: str | Path | None = None, default_name: str = "study") -> Study:
    """Build a :class:`Study` from a parsed TOML/YAML mapping (lengths in mm, E in GPa).

    Format (TOML; YAML has the same keys)::

        name = "my-hexagons"             # output folder name (default: the file's stem)
        title = "Concave hexagons"       # optional
        models = ["rod", "der"]          # optional; default: rod and der where the rod
                                         # model applies (two mirror symmetries), else der
        nodes_per_layer = 160            # full-ring mesh (optional)
        clamp_curvatures = false         # true: out-of-range c -> nearest limit, with a note
        theta_end = 3.141592653589793    # optional, rad
        [section]                        # mm (optional; default t = 0.5, h = 2)
        thickness = 0.5
        height = 2.0
        [material]                       # GPa (optional; default E = 200, nu = 0.3)
        E = 200
        nu = 0.3
        [[rings]]
        polygon = 6                      # or: circle = true / eight = true / chain = "ring.json"
        curvatures = [-1.8, 0.0]         # or curvature = -1.8
        layers = 1                       # optional; >= 2: coiled (full-ring model only)
        size = "source"                  # size convention (optional)
        R0 = 200                         # mm (optional)
        corner_radius = 5                # mm (optional)
        models = ["der"]                 # optional, overrides the top-level models
        label = "my ring"                # optional

    ``chain`` is a path (relative to ``base``) to a JSON ring file in the format of
    :meth:`ringfold.geometry.ArcChainRing.from_dict`, or that mapping inline.
    """
    _check_keys("study", data, _TOP_KEYS)
    name = data.get("name", default_name)
    if not isinstance(name, str):
        raise StudySpecError(f"name = {name!r} is not allowed: it must be a string")
    sec = data.get("section", {})
    _check_keys("section", sec, {"thickness", "height"})
    mat = data.get("material", {})
    _check_keys("material", mat, {"E", "nu"})
    try:
        section = Section(thickness=_number("section.thickness", sec.get("thickness", 0.5)) * _MM,
                          height=_number("section.height", sec.get("height", 2.0)) * _MM)
        material = Material(youngs_modulus=_number("material.E", mat.get("E", 200.0)) * _GPA,
                            poisson_ratio=_number("material.nu", mat.get("nu", 0.3), positive=False))
        loading = Loading(_number("theta_end", data.get("theta_end", math.pi)))
    except StudySpecError:
        raise
    except ValueError as exc:
        raise StudySpecError(str(exc)) from None
    top_models = _models("study", data.get("models"), None)
    clamp = data.get("clamp_curvatures", False)
    if not isinstance(clamp, bool):
        raise StudySpecError(f"clamp_curvatures = {clamp!r} is not allowed: it must be true or false")
    rings = data.get("rings")
    if not isinstance(rings, list) or not rings:
        raise StudySpecError("the study needs a non-empty list of rings ([[rings]] tables in TOML, "
                             "'rings:' list in YAML)")
    base = None if base is None else Path(base)
    notes = data.get("notes", [])
    if isinstance(notes, str):
        notes = [notes]
    if not isinstance(notes, list) or not all(isinstance(n, str) for n in notes):
        raise StudySpecError(f"notes = {notes!r} is not allowed: give a string or a list of strings")
    cases = []
    for k, entry in enumerate(rings):
        entry_models = _models(f"rings[{k}]", entry.get("models") if isinstance(entry, Mapping) else None, top_models)
        for label, ring, listed, note in _ring_entries(k, entry, base, section, clamp):
            models = entry_models
            if models is None:
                models = (Model.ROD, Model.DER) if ring.has_double_mirror_symmetry else (Model.DER,)
            cases.append(StudyCase(label, ring, models, listed, note))
    nodes = data.get("nodes_per_layer", DEFAULT_NODES_PER_LAYER)
    return Study(name, str(data.get("title", name)), tuple(cases), section=section, material=material,
                 loading=loading, nodes_per_layer=nodes, notes=tuple(str(n) for n in notes))


def load_study_spec(path: str | Path) -> Study:
    """Read a study from a TOML (``.toml``) or YAML (``.yaml``, ``.yml``) file.

    See :func:`study_from_dict` for the format; the study's name defaults to the file's stem.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    try:
        text = path.read_text()
    except OSError as exc:
        raise StudySpecError(f"cannot read the study file {path}: {exc.strerror}") from None
    if suffix == ".toml":
        import tomllib

        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise StudySpecError(f"{path}: not valid TOML: {exc}") from None
    elif suffix in (".yaml", ".yml"):
        import yaml

        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise StudySpecError(f"{path}: not valid YAML: {exc}") from None
    else:
        raise StudySpecError(f"{path}: unknown study file type {suffix!r}; allowed: .toml, .yaml, .yml")
    return study_from_dict(data if data is not None else {}, base=path.parent, default_name=path.stem)
