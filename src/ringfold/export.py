"""Data export of a stored fold: the path as NetCDF, the configurations as VTK polylines.

Contract: pure writers of a :class:`~ringfold.results.FoldResult` that was already
computed; nothing is folded or interpreted here.

- :func:`to_dataset` / :func:`write_netcdf`: the whole path as an :class:`xarray.Dataset`
  (NetCDF4 through ``h5netcdf``): per path point ``theta``, ``moment_bar``,
  ``energy_bar`` and the other path columns; per node the arc length ``s``; per path
  point and node the centreline (m), the material frame (rows ``e1, e2, e3``) and the
  curvatures ``k_bar``. Specifications and provenance go into the attributes.
- :func:`write_vtk`: one legacy-VTK ``POLYDATA`` file per configuration (ASCII, written
  by hand: no VTK library needed), a closed polyline through the centreline nodes with
  the frame vectors, the curvatures and the arc length as point data, plus a
  ``.vtk.series`` file (JSON) that ParaView opens as one time series in ``theta``.

Units: SI (m); normalized quantities carry ``_bar`` (``M_bar = M R0 / GJ``,
``U_bar = U R0 / GJ``, ``k_bar = k R0``).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ._version import __version__
from .files import atomic_path, write_text_atomic
from .results import FoldResult

__all__ = ["NETCDF_ENGINE", "to_dataset", "write_netcdf", "write_vtk", "write_vtk_configuration"]

#: xarray engine used for NetCDF files (NetCDF4/HDF5 through h5py, no C netCDF library).
NETCDF_ENGINE = "h5netcdf"

_PATH_COLUMNS = ("moment_bar", "energy_bar", "dtheta_ds", "dmoment_ds", "denergy_ds", "arclength",
                 "stability_parity", "residual_norm", "frame_error", "iterations")


def _attrs(result: FoldResult) -> dict:
    """Scalar NetCDF attributes: the specifications and provenance of the fold."""
    st = result.stiffness
    attrs = {
        "title": f"ringfold fold of {result.ring.description}",
        "ringfold_version": result.version,
        "exported_by": f"ringfold {__version__}",
        "ring": result.ring.description,
        "ring_spec": repr(result.ring),
        "model": result.model.value,
        "options": repr(result.options),
        "status": result.status.value,
        "message": result.message,
        "wall_seconds": float(result.wall_seconds),
        "R0_m": float(result.ring.R0),
        "ring_length_m": float(result.ring.length),
        "deployed_area_m2": float(result.ring.area),
        "layers": int(result.ring.layers),
        "thickness_m": float(result.section.thickness),
        "height_m": float(result.section.height),
        "youngs_modulus_Pa": float(result.material.youngs_modulus),
        "poisson_ratio": float(result.material.poisson_ratio),
        "GJ_Nm2": float(st.GJ),
        "alpha": float(st.alpha),
        "beta": float(st.beta),
        "theta_end": float(result.loading.theta_end),
        "normalization": "M_bar = M R0 / GJ (twisting moment at a loading point), U_bar = U R0 / GJ (whole ring), "
                         "k_bar = k R0",
        "frames": "rows e1 (along the height h), e2 (along the thickness t), e3 (tangent), global components",
        "Conventions": "CF-1.10",
    }
    return attrs


def to_dataset(result: FoldResult):
    """The fold as an :class:`xarray.Dataset`.

    Dimensions: ``point`` (path point), ``node`` (configuration node), ``component``
    (global axes ``E1, E2, E3``), ``axis`` (frame rows ``e1, e2, e3``). Coordinates:
    ``theta(point)`` in rad (not an index: the path may turn back in ``theta``),
    ``s(node)`` in m (arc length from loading corner ``A``).

    Returns
    -------
    xarray.Dataset
    """
    import xarray as xr

    p = result.path
    data = {
        "centreline": (("point", "node", "component"), np.asarray(result.points, dtype=float),
                       {"units": "m", "long_name": "centreline position"}),
        "frames": (("point", "node", "axis", "component"), np.asarray(result.frames, dtype=float),
                   {"units": "1", "long_name": "material frame, rows e1 e2 e3"}),
        "curvature_bar": (("point", "node", "axis"), np.asarray(result.curvature_bar, dtype=float),
                          {"units": "1", "long_name": "curvatures (k1, k2, k3) R0 in the material frame"}),
        "node_segment": (("node",), np.asarray(result.node_segment, dtype=np.int64),
                         {"long_name": "index of the ring piece each node lies on"}),
    }
    units = {"moment_bar": ("1", "twisting moment at a loading point, M R0 / GJ"),
             "energy_bar": ("1", "strain energy of the whole ring, U R0 / GJ"),
             "arclength": ("1", "path arclength of the continuation")}
    for name in _PATH_COLUMNS:
        values = np.asarray(getattr(p, name))
        unit, long_name = units.get(name, ("1", name.replace("_", " ")))
        data[name] = (("point",), values, {"units": unit, "long_name": long_name})
    if p.lowest_eigenvalue is not None:
        data["lowest_eigenvalue"] = (("point",), np.asarray(p.lowest_eigenvalue, dtype=float),
                                     {"units": "1", "long_name": "smallest eigenvalue of the constrained Hessian"})
    coords = {
        "theta": (("point",), np.asarray(p.theta, dtype=float), {"units": "rad", "long_name": "bending angle"}),
        "s": (("node",), np.asarray(result.node_s, dtype=float),
              {"units": "m", "long_name": "arc length from loading corner A"}),
        "component": ("component", ["E1", "E2", "E3"]),
        "axis": ("axis", ["e1", "e2", "e3"]),
    }
    return xr.Dataset(data, coords=coords, attrs=_attrs(result))


def write_netcdf(result: FoldResult, path: str | Path) -> Path:
    """Write :func:`to_dataset` to a NetCDF4 file (engine :data:`NETCDF_ENGINE`)."""
    path = Path(path)
    ds = to_dataset(result)
    with atomic_path(path) as tmp:
        ds.to_netcdf(tmp, engine=NETCDF_ENGINE, invalid_netcdf=False)
    ds.close()
    return path


def _floats(values: np.ndarray) -> str:
    """Rows of numbers, 3 a line (VTK legacy ASCII accepts any whitespace)."""
    flat = np.asarray(values, dtype=float).reshape(-1, 3)
    return "\n".join(" ".join(f"{v:.9g}" for v in row) for row in flat)


def write_vtk_configuration(result: FoldResult, index: int, path: str | Path) -> Path:
    """Write the configuration at path point ``index`` as a legacy-VTK closed polyline.

    ``POINTS`` are the ``n`` centreline nodes (m); ``LINES`` holds one cell of ``n + 1``
    indices (the first node repeated to close the ring). Point data (``FIELD`` arrays):
    ``e1``, ``e2``, ``e3`` (3 components each), ``curvature_bar`` (3 components), ``s``
    (m). Field data of the data set: ``theta``.
    """
    path = Path(path)
    index = range(len(result.path))[index]
    pts = np.asarray(result.points[index], dtype=float)
    frames = np.asarray(result.frames[index], dtype=float)
    n = len(pts)
    theta = float(result.path.theta[index])
    cell = " ".join(str(k) for k in [*range(n), 0])
    lines = [
        "# vtk DataFile Version 3.0",
        f"ringfold {result.model.value} fold of {result.ring.description}, theta = {theta:.9g} rad"[:255],
        "ASCII",
        "DATASET POLYDATA",
        "FIELD FieldData 1",
        "theta 1 1 double",
        f"{theta:.17g}",
        f"POINTS {n} double",
        _floats(pts),
        f"LINES 1 {n + 2}",
        f"{n + 1} {cell}",
        f"POINT_DATA {n}",
    ]
    # all arrays as FIELD data: VTK's legacy reader keeps only the first VECTORS section
    # unless told otherwise, and ParaView shows 3-component field arrays as vectors anyway
    lines.append("FIELD PointFields 5")
    for k, name in enumerate(("e1", "e2", "e3")):
        lines += [f"{name} 3 {n} double", _floats(frames[:, k, :])]
    lines += [f"curvature_bar 3 {n} double", _floats(result.curvature_bar[index]),
              f"s 1 {n} double", "\n".join(f"{v:.9g}" for v in np.asarray(result.node_s, dtype=float))]
    return write_text_atomic(path, "\n".join(lines) + "\n")


def write_vtk(result: FoldResult, folder: str | Path, *, indices: Sequence[int] | None = None,
              stem: str = "fold") -> Path:
    """Write configurations as legacy-VTK polylines and a ParaView ``.vtk.series`` file.

    Parameters
    ----------
    result
        A stored fold.
    folder
        Output folder (created if missing).
    indices
        Path points to write (default: every path point).
    stem
        File names are ``<stem>_<k:04d>.vtk``; the series file is ``<stem>.vtk.series``
        with ``time`` = ``theta`` (rad) of each file where ``theta`` increases along
        ``indices``, else the file's number (ParaView orders a series by time).

    Returns
    -------
    pathlib.Path
        The series file.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    if len(result.path) == 0:
        raise ValueError(f"the fold of {result.ring.description} has an empty path; nothing to export")
    indices = range(len(result.path)) if indices is None else [range(len(result.path))[i] for i in indices]
    thetas = np.asarray(result.path.theta, dtype=float)[list(indices)]
    # ParaView orders a series by time: theta where it increases along the chosen points,
    # the point number where the path turns back in theta (a snap under angle control)
    times = thetas if np.all(np.diff(thetas) > 0) and np.all(np.isfinite(thetas)) else np.arange(len(thetas))
    entries = []
    for k, index in enumerate(indices):
        name = f"{stem}_{k:04d}.vtk"
        write_vtk_configuration(result, index, folder / name)
        entries.append({"name": name, "time": float(times[k])})
    series = folder / f"{stem}.vtk.series"
    write_text_atomic(series, json.dumps({"file-series-version": "1.0", "files": entries}, indent=1) + "\n")
    return series
