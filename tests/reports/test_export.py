"""Data export: the NetCDF round trip through xarray and the VTK polylines (read back by VTK)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from tests.support import reduced_run
from ringfold.cli import main
from ringfold.export import to_dataset, write_netcdf, write_vtk, write_vtk_configuration
from ringfold.results import Model


@pytest.fixture(scope="module")
def computed(tmp_path_factory):
    return reduced_run(tmp_path_factory)


@pytest.fixture(scope="module", params=[Model.ROD, Model.DER], ids=["rod", "der"])
def result(request, computed):
    return computed[0].result("c = -1.8", request.param)


def test_netcdf_round_trip(result, tmp_path):
    import xarray as xr

    path = write_netcdf(result, tmp_path / "fold.nc")
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        p, n = result.points.shape[:2]
        assert dict(ds.sizes) == {"point": p, "node": n, "component": 3, "axis": 3}
        np.testing.assert_array_equal(ds["theta"].values, result.path.theta)
        np.testing.assert_array_equal(ds["s"].values, result.node_s)
        np.testing.assert_array_equal(ds["moment_bar"].values, result.path.moment_bar)
        np.testing.assert_array_equal(ds["energy_bar"].values, result.path.energy_bar)
        np.testing.assert_array_equal(ds["centreline"].values, result.points)
        np.testing.assert_array_equal(ds["frames"].values, result.frames)
        np.testing.assert_array_equal(ds["curvature_bar"].values, result.curvature_bar)
        np.testing.assert_array_equal(ds["stability_parity"].values, result.path.stability_parity)
        assert list(ds["component"].values) == ["E1", "E2", "E3"] and list(ds["axis"].values) == ["e1", "e2", "e3"]
        assert ds["centreline"].dims == ("point", "node", "component")
        assert ds["frames"].dims == ("point", "node", "axis", "component")
        assert ds["centreline"].attrs["units"] == "m" and ds["theta"].attrs["units"] == "rad"
        assert ds.attrs["model"] == result.model.value and ds.attrs["status"] == "completed"
        assert ds.attrs["alpha"] == result.stiffness.alpha and ds.attrs["R0_m"] == result.ring.R0
        if result.model is Model.DER:
            np.testing.assert_array_equal(ds["lowest_eigenvalue"].values, result.path.lowest_eigenvalue)
        else:
            assert "lowest_eigenvalue" not in ds
        # the folded configuration's rows e1, e2, e3 are orthonormal: the frames survived as frames
        F = ds["frames"].isel(point=-1).values
        np.testing.assert_allclose(F @ np.swapaxes(F, 1, 2), np.broadcast_to(np.eye(3), F.shape), atol=1e-6)


def test_dataset_selects_by_theta(result):
    ds = to_dataset(result)
    i = result.index_at(1.0)
    near = ds.isel(point=int(np.argmin(np.abs(ds["theta"].values - 1.0))))
    np.testing.assert_array_equal(near["centreline"].values, result.points[i])


def _parse_vtk(path):
    """A small independent reader of the legacy-VTK ASCII polydata written by export."""
    tokens = path.read_text().split("\n")
    out = {"header": tokens[:4]}
    for k, line in enumerate(tokens):
        words = line.split()
        if words[:1] == ["POINTS"]:
            n = int(words[1])
            out["points"] = np.array([[float(v) for v in tokens[k + 1 + j].split()] for j in range(n)])
        elif words[:1] == ["LINES"]:
            out["lines"] = (int(words[1]), int(words[2]), [int(v) for v in tokens[k + 1].split()])
        elif words[:1] == ["POINT_DATA"]:
            out["point_data"] = int(words[1])
    return out


def test_vtk_polyline_counts_and_coordinates(result, tmp_path):
    index = len(result.path) // 2
    path = write_vtk_configuration(result, index, tmp_path / "conf.vtk")
    parsed = _parse_vtk(path)
    n = result.points.shape[1]
    assert parsed["header"][0] == "# vtk DataFile Version 3.0"
    assert parsed["header"][2:] == ["ASCII", "DATASET POLYDATA"]
    assert parsed["points"].shape == (n, 3)
    np.testing.assert_allclose(parsed["points"], result.points[index], rtol=1e-8, atol=1e-12)  # 9 digits
    cells, size, cell = parsed["lines"]
    assert (cells, size) == (1, n + 2)
    assert cell == [n + 1, *range(n), 0]  # one closed polyline through every node
    assert parsed["point_data"] == n


def test_vtk_files_read_back_by_vtk_with_a_paraview_series(result, tmp_path):
    from vtkmodules.vtkIOLegacy import vtkPolyDataReader
    from vtkmodules.util.numpy_support import vtk_to_numpy

    indices = [0, len(result.path) // 2, len(result.path) - 1]
    series = write_vtk(result, tmp_path, indices=indices)
    entries = json.loads(series.read_text())["files"]
    assert [e["name"] for e in entries] == ["fold_0000.vtk", "fold_0001.vtk", "fold_0002.vtk"]
    assert [e["time"] for e in entries] == [float(result.path.theta[i]) for i in indices]
    n = result.points.shape[1]
    for entry, index in zip(entries, indices):
        reader = vtkPolyDataReader()
        reader.SetFileName(str(tmp_path / entry["name"]))
        reader.Update()
        data = reader.GetOutput()
        assert data.GetNumberOfPoints() == n and data.GetNumberOfLines() == 1
        assert data.GetLines().GetNumberOfConnectivityIds() == n + 1
        np.testing.assert_allclose(vtk_to_numpy(data.GetPoints().GetData()), result.points[index], rtol=1e-8,
                                   atol=1e-12)
        pd = data.GetPointData()
        names = {pd.GetArrayName(k) for k in range(pd.GetNumberOfArrays())}
        assert names == {"e1", "e2", "e3", "curvature_bar", "s"}
        np.testing.assert_allclose(vtk_to_numpy(pd.GetArray("e3")), result.frames[index][:, 2], atol=1e-8)
        assert data.GetFieldData().GetArray("theta").GetValue(0) == float(result.path.theta[index])


def test_cli_export_of_a_study_folder(computed, tmp_path):
    _, out = computed
    r = CliRunner().invoke(main, ["export", str(out), "--out", str(tmp_path), "--frames", "5"])
    assert r.exit_code == 0, r.output
    assert len(list(tmp_path.glob("*.nc"))) == len(list((out / "cache").glob("*.fold.npz"))) == 4
    series = sorted(tmp_path.glob("*/fold.vtk.series"))
    assert len(series) == 4
    assert all(len(json.loads(s.read_text())["files"]) == 5 for s in series)
    bad = CliRunner().invoke(main, ["export", str(tmp_path / "nothing"), "--out", str(tmp_path)])
    assert bad.exit_code == 2
