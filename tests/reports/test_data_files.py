"""Data files: CF attributes on every variable, provenance, short names, a bounded number of frames."""

from __future__ import annotations

import json

import pytest
import xarray as xr
from click.testing import CliRunner

from ringfold import Material, PolygonRing, Section, fold
from ringfold.cli import main
from ringfold.export import NETCDF_ENGINE
from ringfold.io import save_result


def _check_cf(ds):
    for name, var in {**ds.data_vars, **ds.coords}.items():
        assert var.attrs.get("long_name"), name
        if var.dtype.kind in "fiub":  # numbers and flags have units; text has none
            assert "units" in var.attrs, name


@pytest.fixture(scope="module")
def stored(tmp_path_factory):
    folder = tmp_path_factory.mktemp("stored")
    result = fold(PolygonRing(6, -1.8), Section(), Material())
    return save_result(result, folder / "abc123.fold.npz"), result


def test_export_names_files_by_ring_and_model_with_few_frames(stored, tmp_path):
    path, result = stored
    res = CliRunner().invoke(main, ["export", str(path), "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    nc = tmp_path / "6-gon_c-1.8-rod.nc"
    assert nc.is_file() and (tmp_path / "6-gon_c-1.8-rod" / "fold.vtk.series").is_file()
    assert len(result.path) > 49  # so the default frame count matters
    assert len(list((tmp_path / "6-gon_c-1.8-rod").glob("fold_*.vtk"))) <= 49
    with xr.open_dataset(nc, engine=NETCDF_ENGINE) as ds:
        assert ds.sizes["point"] <= 49 and ds.attrs["path_points_total"] == len(result.path)
        _check_cf(ds)
        block = json.loads(ds.attrs["provenance"])
        assert block["inputs"]["ring_parameters"]["curvature"] == -1.8 and block["inputs"]["model"] == "rod"
        assert block["command_line"].startswith("ringfold export") and "ringfold export" in ds.attrs["history"]
    # --frames 0 keeps every path point
    res = CliRunner().invoke(main, ["export", str(path), "--out", str(tmp_path / "all"), "--frames", "0",
                                    "--format", "netcdf"])
    assert res.exit_code == 0, res.output
    with xr.open_dataset(tmp_path / "all" / "6-gon_c-1.8-rod.nc", engine=NETCDF_ENGINE) as ds:
        assert ds.sizes["point"] == len(result.path)


def test_sweep_store_has_cf_attributes_and_provenance(tmp_path):
    from ringfold.sweep import load_store

    store = tmp_path / "s.nc"
    res = CliRunner().invoke(main, ["sweep", "--polygon", "6", "--curvature", "-1.8,0", "--serial", "--quiet",
                                    "--out", str(store)])
    assert res.exit_code == 0, res.output
    ds = load_store(store)
    _check_cf(ds)
    assert ds["theta_at_peak"].attrs["units"] == "rad" and ds["barrier_to_unfold"].attrs["units"] == "1"
    block = json.loads(ds.attrs["provenance"])
    assert block["inputs"]["designs"] == 2 and block["command_line"].startswith("ringfold sweep")
    assert (ds["barrier_to_unfold"] < ds["saddle_energy"]).all()
