"""The stable-state atlas: a ring family's states as functions of the side curvature ``c``.

Contract: :func:`run_atlas` computes the state catalog (:func:`ringfold.states.catalog.state_catalog`)
of a polygon ring at every curvature of a list, on the sweep machinery (one journaled
record per curvature, :func:`ringfold.sweep.runner.run_journaled`: locally, on a Dask
cluster, resumable after an interruption, one writer per store), and assembles the
records into an :class:`Atlas`: the states at each ``c``, linked into *families* (one
state followed across ``c``: consecutive curvatures' states are the same family when
they have the same planarity and turning number, close energies and close energy
profiles along the ring), the curvatures where a family appears or disappears inside
the range (folds in ``c``, located to the grid), and the count of stable states on each
interval of ``c``. :meth:`Atlas.to_dataset` is the labelled NetCDF store.

A record holds, per state: its energy, stability (and by which model), planarity,
turning number, loops, packing ratio, lowest eigenvalues, energies by model and a
coarse energy profile along the ring (:data:`RECORD_PROFILE_BINS` bins) for the linking;
never the configurations (a catalog at one ``c`` has them: ``ringfold states``).
"""

from __future__ import annotations

import functools
import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .._version import __version__
from ..files import write_text_atomic
from ..io import json_ready, spec_key
from ..limits import short_repr
from ..provenance import netcdf_attributes, provenance
from ..results import Model
from ..sweep.evaluate import design_specs
from ..sweep.runner import Backend, check_backend, run_journaled, store_lock
from ..sweep.space import Design, SweepSettings
from ..sweep.store import parts_folder, save_store
from .state import Stability, _profile_distance, energy_profile, symmetry_shifts

__all__ = ["ATLAS_REVISION", "Atlas", "AtlasFamily", "AtlasState", "FamilyEnd", "atlas_from_records",
           "evaluate_catalog_design", "restore_atlas_record", "run_atlas"]

#: Part of every atlas journal key: bump when what a record means changes.
ATLAS_REVISION = "a1"

#: Bins of the energy profile stored per state (for linking states across ``c``).
RECORD_PROFILE_BINS = 72

#: Two states at neighbouring curvatures are one family when their profiles differ by
#: less than this (relative L2, over the ring's symmetries) and their energies by less
#: than :data:`LINK_ENERGY_RTOL` (relative, or absolutely below :data:`LINK_ENERGY_ATOL`).
LINK_PROFILE_TOLERANCE = 0.5
LINK_ENERGY_RTOL = 0.3
LINK_ENERGY_ATOL = 0.05

_STATE_FIELDS = {"energy_bar": float, "stability": str, "planar": bool, "turning_number": float, "loops": int,
                 "packing_ratio": float, "lowest_eigenvalues": list, "model": str, "energies": dict, "profile": list,
                 "found_by": list}


def evaluate_catalog_design(design: Design, settings: SweepSettings = SweepSettings(), *, max_loops: int = 5) -> dict:
    """The catalog of one design as a journal record (never raises for a bad design).

    ``status``: ``completed``, ``invalid`` (rejected design: ``message`` says why) or
    ``error`` (an exception: not journaled, the next run retries it).
    """
    from .catalog import state_catalog

    try:
        ring, section, material, _, _ = design_specs(design, settings)
    except ValueError as exc:
        return {"status": "invalid", "message": str(exc), "curvature": design.curvature}
    t0 = time.perf_counter()
    try:
        catalog = state_catalog(ring, section, material, max_loops=max_loops)
    except Exception as exc:  # one curvature's failure must not stop the atlas  # noqa: BLE001
        return {"status": "error", "message": f"{type(exc).__name__}: {exc}", "curvature": design.curvature}
    states = []
    for s in catalog.states:
        profile = energy_profile(s.configuration, samples=RECORD_PROFILE_BINS)
        states.append({
            "energy_bar": s.energy_bar, "stability": s.stability.value, "planar": s.planar,
            "turning_number": float(s.shape.turning_number), "loops": -1 if s.loops is None else int(s.loops),
            "packing_ratio": math.nan if s.packing_ratio is None else float(s.packing_ratio),
            "lowest_eigenvalues": [float(v) for v in s.lowest_eigenvalues], "model": s.model.value,
            "energies": {m.value: float(e) for m, e in s.model_energies}, "profile": [float(v) for v in profile],
            "found_by": list(s.found_by)})
    return {"status": "completed", "message": "", "curvature": design.curvature, "states": states,
            "barriers": [[b.start, b.end, b.height] for b in catalog.barriers], "notes": list(catalog.notes),
            "seconds": time.perf_counter() - t0}


def restore_atlas_record(record: dict) -> dict:
    """A journaled atlas record checked field by field (JSON nulls back as NaN).

    Raises
    ------
    ValueError
        Naming the first field of the wrong type (a corrupt or foreign part).
    """
    if not isinstance(record, dict) or not isinstance(record.get("status"), str):
        raise ValueError(f"the record {short_repr(record)} has no status")
    out = dict(record)
    states = record.get("states", [])
    if not isinstance(states, list):
        raise ValueError(f"field 'states' = {short_repr(states)} is not a list")
    restored = []
    for k, s in enumerate(states):
        if not isinstance(s, dict):
            raise ValueError(f"states[{k}] = {short_repr(s)} is not a mapping")
        item = {}
        for name, kind in _STATE_FIELDS.items():
            v = s.get(name)
            if v is None and kind is float:
                v = math.nan
            ok = isinstance(v, kind) and not (kind in (int, float) and isinstance(v, bool))
            if kind is float and isinstance(v, int) and not isinstance(v, bool):
                v, ok = float(v), True
            if not ok:
                raise ValueError(f"states[{k}].{name} = {short_repr(v)} is not a {kind.__name__}")
            item[name] = v
        item["profile"] = [math.nan if x is None else float(x) for x in item["profile"]]
        item["lowest_eigenvalues"] = [math.nan if x is None else float(x) for x in item["lowest_eigenvalues"]]
        restored.append(item)
    out["states"] = restored
    return out


@dataclass(frozen=True)
class AtlasState:
    """One state at one curvature, as recorded (see :func:`evaluate_catalog_design`)."""

    curvature: float
    energy_bar: float
    stability: Stability
    planar: bool
    turning_number: float
    loops: int | None
    packing_ratio: float
    lowest_eigenvalues: tuple[float, ...]
    model: Model
    profile: np.ndarray = field(repr=False)
    family: int = -1

    def value(self, quantity: str) -> float:
        return float(getattr(self, quantity))


@dataclass(frozen=True)
class FamilyEnd:
    """Where a family appears or disappears inside the range: between ``bracket[0]`` and
    ``bracket[1]``, its last member at ``curvature`` (a fold in ``c`` to the grid's resolution)."""

    kind: str  # "appears" | "disappears"
    curvature: float
    bracket: tuple[float, float]
    energy_bar: float
    packing_ratio: float

    def value(self, quantity: str) -> float:
        return float(getattr(self, quantity))


@dataclass(frozen=True)
class AtlasFamily:
    """One state followed across ``c``: its members (by increasing ``c``) and its ends."""

    id: int
    members: tuple[AtlasState, ...]
    ends: tuple[FamilyEnd, ...]

    @property
    def loops(self) -> int | None:
        values = [m.loops for m in self.members if m.loops is not None]
        return max(set(values), key=values.count) if values else None

    @property
    def curvature_range(self) -> tuple[float, float]:
        return self.members[0].curvature, self.members[-1].curvature


@dataclass(frozen=True)
class Atlas:
    """The states of a ring family over a list of curvatures (see the module docstring)."""

    title: str
    template: dict
    curvatures: np.ndarray
    states: tuple[tuple[AtlasState, ...], ...]
    families: tuple[AtlasFamily, ...]
    failed: tuple[tuple[float, str], ...] = ()
    notes: tuple[str, ...] = ()
    seconds: float = 0.0
    computed: int = 0
    reused: int = 0

    def stable_counts(self) -> list[tuple[float, int]]:
        """``(c, number of stable states)`` at every curvature whose catalog completed."""
        failed = {c for c, _ in self.failed}
        return [(float(c), sum(1 for s in states if s.stability is Stability.STABLE))
                for c, states in zip(self.curvatures, self.states) if float(c) not in failed]

    def count_intervals(self) -> list[tuple[float, float, int]]:
        """Maximal runs of curvatures with the same number of stable states: ``(c_from, c_to, count)``."""
        out: list[list] = []
        for c, n in self.stable_counts():
            if out and out[-1][2] == n:
                out[-1][1] = c
            else:
                out.append([c, c, n])
        return [tuple(x) for x in out]

    def to_dict(self) -> dict:
        """Plain data (JSON): the template, counts, families with their ends, failures, notes."""
        return json_ready({
            "title": self.title, "template": self.template, "curvatures": list(map(float, self.curvatures)),
            "stable_counts": self.stable_counts(), "count_intervals": self.count_intervals(),
            "max_stable_states": max((n for _, n in self.stable_counts()), default=None),
            "families": [{"id": f.id, "loops": f.loops, "curvature_range": f.curvature_range,
                          "members": [{"curvature": m.curvature, "energy_bar": m.energy_bar,
                                       "stability": m.stability.value, "packing_ratio": m.packing_ratio,
                                       "lowest_eigenvalue": m.lowest_eigenvalues[0] if m.lowest_eigenvalues else None}
                                      for m in f.members],
                          "ends": [{"kind": e.kind, "curvature": e.curvature, "bracket": e.bracket,
                                    "energy_bar": e.energy_bar} for e in f.ends]} for f in self.families],
            "failed": [{"curvature": c, "message": m} for c, m in self.failed], "notes": list(self.notes),
            "seconds": self.seconds, "computed": self.computed, "reused": self.reused})

    def to_dataset(self):
        """The labelled store: dims ``curvature`` x ``slot`` (a state's slot at its ``c``)."""
        import xarray as xr

        slots = max((len(s) for s in self.states), default=0)
        shape = (len(self.curvatures), slots)
        arrays = {name: np.full(shape, fill, dtype=dtype) for name, (dtype, fill) in {
            "energy_bar": (float, math.nan), "turning_number": (float, math.nan), "packing_ratio": (float, math.nan),
            "lowest_eigenvalue": (float, math.nan), "loops": (np.int32, -1), "family": (np.int32, -1)}.items()}
        stability = np.full(shape, "", dtype=object)
        model = np.full(shape, "", dtype=object)
        for i, states in enumerate(self.states):
            for j, s in enumerate(states):
                arrays["energy_bar"][i, j] = s.energy_bar
                arrays["turning_number"][i, j] = s.turning_number
                arrays["packing_ratio"][i, j] = s.packing_ratio
                arrays["lowest_eigenvalue"][i, j] = s.lowest_eigenvalues[0] if s.lowest_eigenvalues else math.nan
                arrays["loops"][i, j] = -1 if s.loops is None else s.loops
                arrays["family"][i, j] = s.family
                stability[i, j] = s.stability.value
                model[i, j] = s.model.value
        dims = ("curvature", "slot")
        descriptions = {"energy_bar": "U R0 / GJ", "turning_number": "of the state's outline in its plane",
                        "packing_ratio": "filled area / deployed area (NaN: not planar)",
                        "lowest_eigenvalue": "of the free ring's Hessian, rigid motions removed, length metric "
                                             "(NaN: the model has none)",
                        "loops": "|turning number| (-1: not planar)", "family": "the state's family (-1: none)"}
        names = {"energy_bar": "normalized strain energy of the state", "turning_number": "turning number",
                 "packing_ratio": "packing ratio", "lowest_eigenvalue": "lowest eigenvalue of the free ring's Hessian",
                 "loops": "number of loops", "family": "family index"}
        # dimensionless quantities: CF units "1"; indices and counts carry none
        data = {k: (dims, v, {"long_name": names[k], "description": descriptions[k],
                              **({} if k in ("loops", "family") else {"units": "1"})})
                for k, v in arrays.items()}
        data["stability"] = (dims, stability.astype(str), {"long_name": "stability of the state",
                                                           "description": "stable | unstable | undecided ('' none)"})
        data["model"] = (dims, model.astype(str), {"long_name": "model",
                                                   "description": "the model whose stability is reported"})
        data["stable_count"] = (("curvature",), np.array([sum(1 for s in st if s.stability is Stability.STABLE)
                                                          for st in self.states], dtype=np.int32),
                                {"long_name": "number of stable states", "description": "stable states at this "
                                                                                        "curvature"})
        attrs = {"title": self.title, "ringfold_version": __version__, "template": json.dumps(self.template),
                 "families": json.dumps(self.to_dict()["families"]), "notes": "\n".join(self.notes),
                 "Conventions": "CF-1.8",
                 **netcdf_attributes(provenance({"template": self.template, "curvatures": list(self.curvatures)}))}
        return xr.Dataset(data, coords={"curvature": ("curvature", np.asarray(self.curvatures, dtype=float),
                                                      {"long_name": "side curvature c = R0 / Rn", "units": "1"}),
                                        "slot": np.arange(slots)}, attrs=attrs)


def _link_cost(a: AtlasState, b: AtlasState, shifts: tuple[int, ...], predicted: float) -> float:
    """Distance between state ``a`` and state ``b`` at the next curvature, ``inf`` when they
    cannot be one family; ``predicted`` is the family's energy extrapolated to ``b``'s ``c``."""
    if a.planar != b.planar or (a.planar and round(abs(a.turning_number)) != round(abs(b.turning_number))):
        return math.inf
    dU = abs(predicted - b.energy_bar)
    if dU > max(LINK_ENERGY_ATOL, LINK_ENERGY_RTOL * max(abs(predicted), abs(b.energy_bar))):
        return math.inf
    if max(abs(a.energy_bar), abs(b.energy_bar)) <= LINK_ENERGY_ATOL:
        return 0.0  # the stress-free deployed ring
    d = _profile_distance(a.profile, b.profile, shifts)
    if not d <= LINK_PROFILE_TOLERANCE:
        return math.inf
    return d + dU / max(abs(b.energy_bar), 1.0)


def _families(states: list[list[AtlasState]], shifts, completed: list[bool]):
    """Link the states of consecutive (completed) curvatures into families, greedily by cost
    (each family's energy extrapolated linearly from its last two members)."""
    family_of: dict[tuple[int, int], int] = {}
    members: list[list[tuple[int, int]]] = []
    previous = None
    for i, here in enumerate(states):
        if not completed[i]:
            previous = None
            continue
        taken: set[int] = set()
        if previous is not None:
            pairs = []
            for a, sa in enumerate(states[previous]):
                chain = members[family_of[(previous, a)]]
                for j, b in enumerate(here):
                    predicted = sa.energy_bar
                    if len(chain) >= 2:
                        (i1, j1), (i2, j2) = chain[-2], chain[-1]
                        s1, s2 = states[i1][j1], states[i2][j2]
                        if s2.curvature != s1.curvature:
                            slope = (s2.energy_bar - s1.energy_bar) / (s2.curvature - s1.curvature)
                            predicted = s2.energy_bar + slope * (b.curvature - s2.curvature)
                    pairs.append((_link_cost(sa, b, shifts, predicted), a, j))
            pairs.sort()
            used_prev: set[int] = set()
            for cost, a, j in pairs:
                if not math.isfinite(cost) or a in used_prev or j in taken:
                    continue
                fam = family_of[(previous, a)]
                family_of[(i, j)] = fam
                members[fam].append((i, j))
                used_prev.add(a)
                taken.add(j)
        for j in range(len(here)):
            if j not in taken:
                family_of[(i, j)] = len(members)
                members.append([(i, j)])
        previous = i
    return members


def atlas_from_records(template: dict, curvatures: Sequence[float], records: Sequence[dict], ring,
                       notes: Sequence[str] = ()) -> Atlas:
    """An :class:`Atlas` from one record per curvature (:func:`evaluate_catalog_design`).

    ``ring`` is any member of the family (for its symmetries).
    """
    curvatures = np.asarray(curvatures, dtype=float)
    shifts = symmetry_shifts(ring, RECORD_PROFILE_BINS)
    states: list[list[AtlasState]] = []
    completed, failed = [], []
    for c, record in zip(curvatures, records):
        ok = record.get("status") == "completed"
        completed.append(ok)
        if not ok:
            failed.append((float(c), f"{record.get('status')}: {record.get('message', '')}"))
        states.append([AtlasState(float(c), float(s["energy_bar"]), Stability(s["stability"]), bool(s["planar"]),
                                  float(s["turning_number"]), None if s["loops"] < 0 else int(s["loops"]),
                                  float(s["packing_ratio"]), tuple(s["lowest_eigenvalues"]), Model(s["model"]),
                                  np.asarray(s["profile"], dtype=float))
                       for s in (record.get("states", []) if ok else [])])
    members = _families(states, shifts, completed)
    done = [i for i, ok in enumerate(completed) if ok]
    first, last = (done[0], done[-1]) if done else (0, -1)
    families = []
    for fam, idx in enumerate(members):
        for i, j in idx:
            states[i][j] = replace(states[i][j], family=fam)
        ms = tuple(states[i][j] for i, j in idx)
        ends = []
        i0, i1 = idx[0][0], idx[-1][0]
        if i0 > first and completed[i0 - 1]:
            ends.append(FamilyEnd("appears", ms[0].curvature, (float(curvatures[i0 - 1]), ms[0].curvature),
                                  ms[0].energy_bar, ms[0].packing_ratio))
        if i1 < last and completed[i1 + 1]:
            ends.append(FamilyEnd("disappears", ms[-1].curvature, (ms[-1].curvature, float(curvatures[i1 + 1])),
                                  ms[-1].energy_bar, ms[-1].packing_ratio))
        families.append(AtlasFamily(fam, ms, tuple(ends)))
    title = (f"{template.get('sides')}-gon, rc/R0 = {template.get('corner_ratio')}, h/t = {template.get('aspect')}, "
             f"nu = {template.get('nu')}, {template.get('layers')} layer(s)")
    return Atlas(title, dict(template), curvatures, tuple(tuple(s) for s in states), tuple(families), tuple(failed),
                 tuple(notes))


def run_atlas(sides: int, curvatures: Sequence[float], store: str | Path, *, layers: int = 1,
              corner_ratio: float = 0.025, aspect: float = 4.0, nu: float = 0.3,
              settings: SweepSettings = SweepSettings(), backend: Backend | str = Backend.LOCAL,
              scheduler: str | None = None, workers: int = 2, max_loops: int = 5,
              progress: Callable[[int, int], None] | None = None,
              on_start: Callable[[int, int], None] | None = None, lock_timeout: float = 0.0) -> Atlas:
    """The atlas of the ``sides``-gon over ``curvatures`` (see the module docstring).

    Parameters
    ----------
    store
        NetCDF path of the atlas; its journal is ``<store>.parts/`` (one part per
        curvature, kept: a second run computes only what is missing), its lock
        ``<store>.lock``. A JSON twin ``<store>.json`` holds :meth:`Atlas.to_dict`.
    layers, corner_ratio, aspect, nu
        The family's fixed parameters (``rc / R0``, ``h / t``, Poisson's ratio).
    settings
        Shared SI settings (``R0``, ``t``, ``E``, size convention).
    backend, scheduler, workers, progress, on_start, lock_timeout
        As for :func:`ringfold.sweep.runner.run_sweep`.
    """
    backend = check_backend(backend)
    if not curvatures:
        raise ValueError("an atlas needs at least one curvature")
    designs = [Design(sides=sides, layers=layers, curvature=float(c), corner_ratio=corner_ratio, aspect=aspect, nu=nu,
                      model=Model.DER) for c in curvatures]
    keys = []
    for d in designs:
        try:
            ring, section, material, _, _ = design_specs(d, settings)
            keys.append(spec_key(ring, section, material, "states", ATLAS_REVISION, max_loops))
        except ValueError:
            keys.append(spec_key("invalid", d, settings, "states", ATLAS_REVISION))
    store = Path(store)
    evaluate = functools.partial(evaluate_catalog_design, max_loops=max_loops)
    with store_lock(store, lock_timeout):
        run = run_journaled(designs, keys, parts_folder(store), evaluate, settings, backend=backend,
                            scheduler=scheduler, workers=workers, progress=progress, on_start=on_start,
                            restore=restore_atlas_record)
        records = [run.records.get(k) or {"status": "error", "message": "not evaluated"} for k in keys]
        template = {"sides": sides, "layers": layers, "corner_ratio": corner_ratio, "aspect": aspect, "nu": nu,
                    **settings.to_dict(), "max_loops": max_loops}
        member = next((design_specs(d, settings)[0] for d in designs if _valid(d, settings)), None)
        if member is None:
            raise ValueError(f"no curvature of the list gives a valid {sides}-gon: "
                             f"{records[0].get('message', '')}")
        notes = [f"{run.computed} catalog(s) computed, {run.reused} reused from the journal"]
        atlas = atlas_from_records(template, [d.curvature for d in designs], records, member, notes)
        atlas = replace(atlas, seconds=run.seconds, computed=run.computed, reused=run.reused)
        save_store(atlas.to_dataset(), store)
        write_text_atomic(Path(str(store) + ".json"), json.dumps(atlas.to_dict(), indent=1) + "\n")
    return atlas


def _valid(design: Design, settings: SweepSettings) -> bool:
    try:
        design_specs(design, settings)
    except ValueError:
        return False
    return True
