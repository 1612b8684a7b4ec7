"""`ringfold states`, `ringfold branches`, `ringfold atlas`: real runs, JSON, files, bad input."""

from __future__ import annotations

import json
import math

import pytest
from click.testing import CliRunner

from ringfold.cli import main
from ringfold.geometry import CircleRing
from ringfold.section import Material, Section, Stiffness


def run(args):
    return CliRunner().invoke(main, args, catch_exceptions=False)


def test_states_of_the_circle_as_json_and_files(tmp_path):
    res = run(["states", "--circle", "--json", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.output)
    assert json.loads((tmp_path / "states.json").read_text())["states"] == doc["states"]
    assert (tmp_path / "states.png").stat().st_size > 0 and (tmp_path / "levels.png").stat().st_size > 0
    by_loops = {}
    for s in doc["states"]:
        if s["loops"] is not None:
            by_loops.setdefault(s["loops"], []).append(s)
        else:
            assert "loops" in s["null_reasons"] and s["packing_ratio"] is None
    assert all(n % 2 == 1 for n in by_loops)  # a single-layer ring reaches odd covers only
    deployed = min(doc["states"], key=lambda s: s["energy_bar"])
    assert deployed["loops"] == 1 and deployed["stability"] == "stable" and deployed["energy_bar"] < 1e-9
    stiffness = Stiffness(Section(), Material())
    L_bar = CircleRing().length / CircleRing().R0
    three = [s for s in by_loops[3] if s["stability"] == "stable"]
    assert len(three) == 1
    # the three-covered circle: U = alpha (4 pi / L)^2 L / 2 (SPEC 8), both models
    assert three[0]["energies_by_model"]["rod"] == pytest.approx(8 * math.pi**2 * stiffness.alpha / L_bar, rel=1e-6)
    assert three[0]["energies_by_model"]["der"] == pytest.approx(three[0]["energies_by_model"]["rod"], rel=1e-3)
    assert three[0]["packing_ratio"] == pytest.approx(1 / 9, rel=1e-2)


def test_states_text_output_names_every_state(tmp_path):
    res = run(["states", "--polygon", "6", "--curvature", "0", "--model", "rod", "--out", str(tmp_path),
               "--no-figures", "-q"])
    assert res.exit_code == 0, res.output
    assert "3 loops" in res.output and "barrier 0 ->" in res.output and "sees only states" in res.output


@pytest.mark.parametrize("args, message", [
    (["states", "--polygon", "5", "--model", "rod"], "two mirror"),
    (["states", "--polygon", "6", "--curvature", "9"], "outside"),
    (["states", "--max-loops", "0"], "0"),
    (["branches", "--polygon", "6", "--nodes", "100"], "--model der"),
    (["atlas", "--curvature", "admissible:x"], "COUNT"),
    (["atlas", "--curvature", "admissible:1"], "outside the allowed range"),
    (["atlas", "--curvature", "a,b"], "give numbers"),
    (["atlas", "--aspect", "0.5"], "--aspect"),
    (["atlas", "--nu", "0.7"], "--nu"),
    (["atlas", "--serial", "--scheduler", "tcp://127.0.0.1:1"], "one of --serial"),
])
def test_bad_input_is_refused_with_a_message(args, message, tmp_path):
    res = CliRunner().invoke(main, args + (["--out", str(tmp_path / "x")] if args[0] != "atlas" else
                                           ["--out", str(tmp_path / "a.nc")]))
    assert res.exit_code == 2, res.output
    assert message in res.output and "Traceback" not in res.output


def test_branches_of_the_hexagon(tmp_path):
    res = run(["branches", "--polygon", "6", "--curvature", "0", "--json", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.output)
    path = doc["branches"][0]
    assert path["origin"] is None and path["theta_min"] == 0.0 and path["theta_max"] == pytest.approx(math.pi)
    # the moment vanishes at the flat start and at the three unloaded states the path meets
    assert [s["stability"] for s in doc["states"]] == ["stable", "unstable", "stable"]
    # per point, the stability index's parity under angle control: it starts even and changes only
    # at a fold in theta or a branch point (this path has neither: the snap is one of moment control)
    parity = path["stability_index_parity"]
    changes = sum(1 for a, b in zip(parity, parity[1:]) if a != b)
    assert len(parity) == path["points"] and parity[0] == 0
    assert changes == len(path["folds"]) + len(doc["branch_points"]) == 0
    assert (tmp_path / "branches.png").stat().st_size > 0


@pytest.mark.slow
def test_atlas_runs_resumes_and_writes_its_store(tmp_path):
    store = tmp_path / "atlas.nc"
    args = ["atlas", "--polygon", "6", "--curvature", "-1:1:3", "--serial", "--json", "--out", str(store)]
    first = run(args)
    assert first.exit_code == 0, first.output
    doc = json.loads(first.output)
    assert doc["computed"] == 3 and doc["reused"] == 0
    assert [c for c, _ in doc["stable_counts"]] == pytest.approx([-1.0, 0.0, 1.0])
    # deployed, three loops and the inverted ring are stable at each of these curvatures
    assert all(n >= 3 for _, n in doc["stable_counts"])
    second = run(args)
    assert json.loads(second.output)["computed"] == 0 and json.loads(second.output)["reused"] == 3
    import xarray as xr

    with xr.open_dataset(store, engine="h5netcdf") as ds:
        assert ds.sizes["curvature"] == 3 and list(ds["stable_count"].values) == [n for _, n in doc["stable_counts"]]
        energies = ds["energy_bar"].values
        families = ds["family"].values
        # every variable is named (CF long_name), the dimensionless ones with units "1", and
        # the store says what made it
        assert all("long_name" in ds[v].attrs for v in list(ds.data_vars) + ["curvature"])
        assert ds["energy_bar"].attrs["units"] == "1" and "units" not in ds["loops"].attrs
        made = json.loads(ds.attrs["provenance"])
        assert made["inputs"]["curvatures"] == pytest.approx([-1.0, 0.0, 1.0]) and "atlas" in made["command_line"]
    # the deployed ring (U = 0) is one family across the three curvatures
    deployed = {int(families[i, j]) for i in range(3) for j in range(energies.shape[1]) if energies[i, j] < 1e-9}
    assert len(deployed) == 1
    assert (tmp_path / "atlas-map.png").stat().st_size > 0 and (tmp_path / "atlas-gallery.png").stat().st_size > 0
