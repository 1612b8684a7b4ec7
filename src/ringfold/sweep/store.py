"""The crash-safe journal and the consolidated NetCDF store of a sweep.

Contract: the journal of a sweep is the folder ``<store>.parts/``: every finished
design's record is written there as ``<key>.json`` atomically (:func:`ringfold.io.atomic_path`),
where ``key`` is :func:`ringfold.sweep.evaluate.design_key`. :func:`read_parts` reads
the journal back; :func:`build_dataset` consolidates records into one labelled
:class:`xarray.Dataset` with one entry per design along ``design``;
:func:`save_store` / :func:`load_store` write and read it (NetCDF through h5netcdf). The
store is derived data: delete it and the next run rebuilds it from the journal. xarray
is imported only inside the store functions.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .._version import __version__
from ..export import cf_attributes
from ..files import atomic_path, write_text_atomic
from ..io import json_ready
from ..limits import short_repr
from .space import DESIGN_PARAMETERS, Design

__all__ = ["STORE_FIELDS", "build_dataset", "load_store", "parts_folder", "read_parts", "restore_record", "save_store",
           "write_part"]

#: Stored per design: name -> (dtype, fill value, description). Lists (zero crossings,
#: stable states) are stored padded with NaN along their own dimension.
STORE_FIELDS: dict[str, tuple[str, Any, str]] = {
    "status": ("str", "", "completed | failed (path stopped early) | invalid (design rejected) | error"),
    "stop_reason": ("str", "", "why the path ended: completed or the stop reason (ringfold.results.FoldStatus)"),
    "message": ("str", "", "why the path ended, or why the design failed"),
    "state": ("str", "", "foldable | inverts | unfoldable | unknown"),
    "peak_moment": ("f8", math.nan, "M_bar = M R0 / GJ at the snapping point (NaN: no interior maximum)"),
    "theta_at_peak": ("f8", math.nan, "rad"),
    "energy_at_pi": ("f8", math.nan, "U_bar = U R0 / GJ at theta = pi"),
    "energy_at_pi_force_free": ("f8", math.nan, "U_bar of the force-free folded state, 8 pi^2 alpha R0 / L_ring"),
    "saddle_energy": ("f8", math.nan, "U_bar of the highest unstable unloaded equilibrium on the path"),
    "barrier_to_fold": ("f8", math.nan, "saddle_energy - U_bar(0): barrier height from the deployed ring"),
    "barrier_to_unfold": ("f8", math.nan, "saddle_energy - U_bar(pi): barrier height from the folded state"),
    "moment_at_end": ("f8", math.nan, "M_bar at the end of the path"),
    "theta_end": ("f8", math.nan, "rad"),
    "bistable": ("bool", False, "two stable unloaded states along the path (false also where unknown: see state)"),
    "loops": ("i4", -1, "loops of the folded shape (|turning number|); -1 where the path did not reach pi"),
    "packing_ratio": ("f8", math.nan, "filled area of the folded shape / deployed area"),
    "straight_sides": ("bool", False, "folded side curvature below 10 % of 4 pi / L_ring (false also where unknown)"),
    "self_intersecting": ("bool", False, "the folded strip passes through itself (false also where unknown)"),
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


_JSON_TYPES = {"str": (str,), "f8": (int, float), "i4": (int,), "bool": (bool,)}


def restore_record(record: dict) -> dict:
    """A journaled record checked field by field, with JSON nulls back as the fields' fills.

    Raises
    ------
    ValueError
        Naming the first field whose value has the wrong type (a corrupt or foreign part).
    """
    if not isinstance(record, dict):
        raise ValueError(f"the record is a {type(record).__name__}, not a mapping")
    out = {}
    for k, v in record.items():
        if k in STORE_FIELDS:
            kind, fill = STORE_FIELDS[k][0], STORE_FIELDS[k][1]
            if v is None:
                v = fill
            elif not isinstance(v, _JSON_TYPES[kind]) or (kind != "bool" and isinstance(v, bool)):
                raise ValueError(f"field {k!r} = {short_repr(v)} is not a {kind} value")
        elif k in _LIST_FIELDS:
            if not isinstance(v, list) or not all(x is None or (isinstance(x, (int, float)) and not isinstance(x, bool))
                                                  for x in v):
                raise ValueError(f"field {k!r} = {short_repr(v)} is not a list of numbers")
            v = [math.nan if x is None else x for x in v]
        out[k] = v
    return out


def write_part(folder: Path, key: str, design: Design, record: dict) -> Path:
    """Journal one finished design as ``<folder>/<key>.json`` (atomic)."""
    path = folder / f"{key}.json"
    doc = {"key": key, "ringfold": __version__, "design": design.parameters(), "record": record}
    return write_text_atomic(path, json.dumps(json_ready(doc), sort_keys=True) + "\n")


def read_parts(folder: str | Path, rejected: list | None = None,
               restore: Callable[[dict], dict] = restore_record) -> dict[str, dict]:
    """``{key: record}`` of the journal.

    Temporary files are ignored; a part that cannot be read, is not a journal part or
    holds a record that ``restore`` refuses (``ValueError``) is left out (so its design is
    evaluated again) and, when ``rejected`` is given, reported there as ``(path, reason)``.
    """
    folder = Path(folder)
    out = {}
    if not folder.is_dir():
        return out
    for path in sorted(folder.glob("*.json")):
        try:
            doc = json.loads(path.read_text())
            if not (isinstance(doc, dict) and doc.get("key") == path.stem and isinstance(doc.get("record"), dict)):
                raise ValueError("not a journal part of this sweep (no matching key and record)")
            out[path.stem] = restore(doc["record"])
        except (OSError, ValueError, RecursionError) as exc:
            if rejected is not None:
                rejected.append((path, str(exc) if not isinstance(exc, RecursionError) else "nested too deeply"))
    return out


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
        values = [fill if r.get(name) is None else r[name] for r in records]
        if dtype == "str":
            arr = np.array([str(v) for v in values], dtype=object).astype(str) if n else np.array([], dtype=str)
        elif dtype == "bool":
            arr = np.array([bool(v) for v in values], dtype=bool)
        elif dtype == "i4":
            arr = np.array([int(v) for v in values], dtype=np.int32)
        else:
            arr = np.array([float(v) for v in values], dtype=np.float64)
        data[name] = ("design", arr, {"description": doc, **cf_attributes(name)})
    for name, dim in _LIST_FIELDS.items():
        lists = [list(r.get(name, [])) for r in records]
        width = max((len(v) for v in lists), default=0)
        arr = np.full((n, width), np.nan)
        for i, v in enumerate(lists):
            arr[i, :len(v)] = v
        data[name] = (("design", dim), arr, {"description": f"rad, padded with NaN along {dim}", **cf_attributes(name)})
    ds = xr.Dataset(data, coords=coords, attrs=dict(attrs or {}))
    for name in ds.coords:
        ds[name].attrs.update(cf_attributes(name))
    ds["ok"] = ("design", ds["status"].values == "completed",
                {"description": "the fold reached theta_end", **cf_attributes("ok")})
    return ds


def save_store(ds, path: str | Path) -> Path:
    """Write the store to NetCDF (h5netcdf) atomically: a crash never leaves half a file."""
    with atomic_path(path) as tmp:
        ds.to_netcdf(tmp, engine="h5netcdf")
    return Path(path)


def load_store(path: str | Path):
    """Read a store written by :func:`run_sweep` into memory (the file is closed again)."""
    import xarray as xr

    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return ds.load()
