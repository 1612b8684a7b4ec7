"""The command line: real folds through `ringfold fold`, JSON keys, files, bad input."""

import json
import math

import pytest
from click.testing import CliRunner

from ringfold.cli import main
from ringfold.geometry import SizeConvention
from ringfold.studies.catalog import SPEC_SINGLE_LAYER_CASES, clamp_to_admissible

REQUIRED_KEYS = {"packing_ratio", "peak_moment", "theta_at_peak", "energy_at_pi", "loops", "state", "bistable",
                 "straight_sides", "self_intersecting", "admissible_curvature", "status", "wall_seconds"}


def run(args):
    return CliRunner().invoke(main, args, catch_exceptions=False)


def test_fold_json_keys_and_files(tmp_path):
    res = run(["fold", "--polygon", "6", "--curvature", "-1.8", "--json", "--out", str(tmp_path), "--no-figures"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.output)
    assert REQUIRED_KEYS <= data.keys()
    assert 0.0 < data["packing_ratio"] < 1.0
    assert data["state"] in {"foldable", "inverts", "unfoldable"}
    assert data["loops"] == 3 and data["bistable"] is True and data["straight_sides"] is True
    assert data["peak_moment"] > 0 and 0 < data["theta_at_peak"] < math.pi
    assert data["admissible_curvature"][0] == pytest.approx(-2 * math.pi / 3, abs=1e-9)
    assert data["status"] == "completed" and data["wall_seconds"] > 0
    # the same summary is on disk, and the curves file starts at theta = 0 and ends at pi
    assert json.loads((tmp_path / "summary.json").read_text())["peak_moment"] == data["peak_moment"]
    lines = (tmp_path / "curves.csv").read_text().splitlines()
    assert lines[0].startswith("theta,moment_bar,energy_bar")
    assert float(lines[1].split(",")[0]) == 0.0
    assert float(lines[-1].split(",")[0]) == pytest.approx(math.pi, abs=1e-9)


def test_fold_summary_and_figures(tmp_path):
    res = run(["fold", "--polygon", "6", "--curvature", "0", "--out", str(tmp_path), "--quiet"])
    assert res.exit_code == 0, res.output
    assert "snapping point" in res.output and "packing ratio" in res.output and "foldable" in res.output
    for name in ("moment.png", "energy.png", "shapes.png", "snapshots.png", "curves.csv", "summary.json"):
        assert (tmp_path / name).stat().st_size > 0


def test_dimensional_options_do_not_change_normalized_answers(tmp_path):
    a = json.loads(run(["fold", "--json", "--no-figures", "--out", str(tmp_path / "a")]).output)
    b = json.loads(run(["fold", "--json", "--no-figures", "--out", str(tmp_path / "b"), "--R0", "400",
                        "--corner-radius", "10", "--thickness", "1", "--height", "4", "--E", "70"]).output)
    assert b["peak_moment"] == pytest.approx(a["peak_moment"], rel=1e-9)
    c = json.loads(run(["fold", "--json", "--no-figures", "--out", str(tmp_path / "c"), "--height", "3"]).output)
    from ringfold.section import torsion_factor

    assert c["alpha"] == pytest.approx(1.3 / (2 * torsion_factor(6.0)), rel=1e-12)  # h/t = 3 mm / 0.5 mm
    assert c["beta"] == pytest.approx(c["alpha"] * 36, rel=1e-12)
    assert c["peak_moment"] != pytest.approx(a["peak_moment"], rel=1e-3)


@pytest.mark.parametrize("sides, listed", [(n, c) for n, cs in SPEC_SINGLE_LAYER_CASES.items() for c in cs])
def test_every_spec_case_runs_from_the_command_line(tmp_path, sides, listed):
    c, _ = clamp_to_admissible(sides, listed, SizeConvention.SOURCE)
    res = run(["fold", "--polygon", str(sides), "--curvature", repr(c), "--json", "--no-figures", "--out", str(tmp_path)])
    data = json.loads(res.output)
    # a trustworthy result: completed, exact folded energy, consistent classification
    assert data["status"] == "completed"
    assert data["energy_at_pi"] == pytest.approx(data["energy_at_pi_force_free"], rel=1e-4)
    assert data["state"] in {"foldable", "inverts"}
    assert (data["state"] == "inverts") == (data["loops"] == 1)


def test_circle_and_size_option(tmp_path):
    data = json.loads(run(["fold", "--circle", "--json", "--no-figures", "--out", str(tmp_path)]).output)
    assert data["packing_ratio"] == pytest.approx(1 / 9, rel=1e-3)
    assert data["admissible_curvature"] is None
    length = json.loads(run(["fold", "--curvature", "2", "--size", "length", "--json", "--no-figures",
                             "--out", str(tmp_path)]).output)
    source = json.loads(run(["fold", "--curvature", "2", "--json", "--no-figures", "--out", str(tmp_path)]).output)
    assert length["admissible_curvature"][1] > source["admissible_curvature"][1]
    assert length["peak_moment"] != pytest.approx(source["peak_moment"], rel=1e-3)


@pytest.mark.parametrize("args, message", [
    (["--curvature", "-2.5"], "curvature -2.5 is outside [-2.0943, 3.0000]"),
    (["--polygon", "8", "--curvature", "3.7"], "outside [-3.0785, 3.6131]"),
    (["--polygon", "2"], "integer >= 3"),
    (["--polygon", "5"], "even number of sides"),
    (["--thickness", "0"], "--thickness 0 mm"),
    (["--R0", "-200"], "--R0 -200 mm"),
    (["--corner-radius", "300"], "(0, R0 = 200 mm]"),
    (["--nu", "0.7"], "(-1, 0.5)"),
    (["--size", "diameter"], "'diameter' is not one of"),
])
def test_bad_input_names_value_and_range(args, message, tmp_path):
    res = CliRunner().invoke(main, ["fold", "--json", "--out", str(tmp_path), *args])
    assert res.exit_code == 2
    assert message in res.output


def test_range_command():
    res = run(["range", "--polygon", "6"])
    assert res.exit_code == 0 and "[-2.094395, 3.000000]" in res.output


def test_full_ring_model_from_the_command_line(tmp_path):
    rod = json.loads(run(["fold", "--curvature", "-1", "--json", "--no-figures", "--out", str(tmp_path / "r")]).output)
    der = json.loads(run(["fold", "--curvature", "-1", "--model", "der", "--nodes", "120", "--json", "--no-figures",
                          "--out", str(tmp_path / "d")]).output)
    assert REQUIRED_KEYS <= der.keys() and der["model"] == "der" and rod["model"] == "rod"
    # same keys, same meaning: the coarse full-ring mesh is within 1 % of the rod model
    assert der["peak_moment"] == pytest.approx(rod["peak_moment"], rel=0.01)
    assert der["packing_ratio"] == pytest.approx(rod["packing_ratio"], abs=0.003)
    assert der["state"] == rod["state"]


def test_double_layer_and_general_rings_need_the_full_ring_model(tmp_path):
    res = CliRunner().invoke(main, ["fold", "--polygon", "4", "--layers", "2", "--out", str(tmp_path)])
    assert res.exit_code == 2 and "use --model der" in res.output
    ring_file = tmp_path / "ring.json"
    ring_file.write_text(json.dumps({"name": "two arcs", "R0": 200, "pieces": [{"arc": {"radius": 200, "angle": 360}}]}))
    res = CliRunner().invoke(main, ["fold", "--ring-file", str(ring_file), "--out", str(tmp_path)])
    assert res.exit_code == 2 and "use --model der" in res.output
    res = CliRunner().invoke(main, ["fold", "--nodes", "100", "--out", str(tmp_path)])
    assert res.exit_code == 2 and "--model der" in res.output


def test_ring_file_circle_matches_the_circle(tmp_path):
    ring_file = tmp_path / "ring.json"
    ring_file.write_text(json.dumps({"name": "circle", "R0": 200, "pieces": [{"arc": {"radius": 200, "angle": 360}}],
                                     "symmetric": True}))
    a = json.loads(run(["fold", "--ring-file", str(ring_file), "--json", "--no-figures", "--out", str(tmp_path)]).output)
    b = json.loads(run(["fold", "--circle", "--json", "--no-figures", "--out", str(tmp_path)]).output)
    assert a["peak_moment"] == pytest.approx(b["peak_moment"], rel=1e-9)


def test_bad_ring_file(tmp_path):
    ring_file = tmp_path / "ring.json"
    ring_file.write_text(json.dumps({"pieces": [{"arc": {"radius": 100, "angle": 300}}]}))
    res = CliRunner().invoke(main, ["fold", "--ring-file", str(ring_file), "--model", "der", "--out", str(tmp_path)])
    assert res.exit_code == 2 and "total turning" in res.output
    ring_file.write_text(json.dumps({"pieces": [{"spiral": {}}]}))
    res = CliRunner().invoke(main, ["fold", "--ring-file", str(ring_file), "--model", "der", "--out", str(tmp_path)])
    assert res.exit_code == 2 and "pieces[0]: unknown key 'spiral'; allowed: arc, line" in res.output


@pytest.mark.slow
def test_double_layer_square_runs_from_the_command_line(tmp_path):
    # the command: ringfold fold --polygon 4 --layers 2 --curvature -1 --model der
    res = run(["fold", "--polygon", "4", "--layers", "2", "--curvature", "-1", "--model", "der", "--json",
               "--out", str(tmp_path)])
    data = json.loads(res.output)
    assert data["status"] == "completed"
    assert data["energy_at_pi"] == pytest.approx(data["energy_at_pi_force_free"], rel=1e-2)
    assert data["state"] in {"foldable", "inverts", "unfoldable"} and 0 < data["packing_ratio"] < 1
    for name in ("moment.png", "energy.png", "shapes.png", "snapshots.png"):
        assert (tmp_path / name).stat().st_size > 0


def test_eight_from_the_command_line(tmp_path):
    data = json.loads(run(["fold", "--eight", "--json", "--no-figures", "--out", str(tmp_path)]).output)
    assert data["loops"] == 1 and data["straight_sides"] is True and data["state"] == "inverts"


def test_the_printed_limits_are_accepted(tmp_path):
    """Range messages round inward, so every printed limit can be typed back."""
    import re

    res = CliRunner().invoke(main, ["fold", "--curvature", "-2.5", "--json", "--no-figures", "--out", str(tmp_path)])
    low, high = map(float, re.search(r"outside \[(\S+), (\S+)\]", res.output).groups())
    for c in (low, high):
        ok = CliRunner().invoke(main, ["fold", "--curvature", str(c), "--json", "--no-figures", "--out",
                                       str(tmp_path / str(c))])
        assert ok.exit_code in (0, 1), ok.output  # folded (a limit may fail to reach pi), not refused


@pytest.mark.slow
def test_fold_with_contact_reports_gaps_that_never_go_negative(tmp_path):
    res = run(["fold", "--polygon", "6", "--curvature", "-2.09", "--model", "der", "--nodes", "120", "--contact",
               "--json", "--no-figures", "--out", str(tmp_path)])
    assert res.exit_code in (0, 1), res.output
    data = json.loads(res.output)
    assert data["contact"]["min_gap"] is not None and data["contact"]["min_gap"] >= 0.0
    assert data["contact"]["max_pairs"] > 0
    assert data["extra"]["passes_through_itself"] is False  # the strands touched instead


def test_a_fold_that_passes_through_itself_says_so_and_warns(tmp_path):
    res = CliRunner().invoke(main, ["fold", "--circle", "--no-figures", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    line = next(x for x in res.stdout.splitlines() if "classification" in x)
    assert "foldable, passing through itself at theta = 2." in line
    assert "warning: the path passes through itself" in res.stderr and "--contact" in res.stderr


@pytest.mark.parametrize("args, message", [
    (["--contact"], "--model der"),
    (["--model", "der", "--contact-width", "0.3"], "add --contact"),
    (["--model", "der", "--contact", "--contact-width", "3"], "--contact-width 3.0 is outside (0, 2]"),
    (["--model", "der", "--contact", "--contact-force", "-1"], "--contact-force must be positive"),
])
def test_contact_options_are_checked(args, message, tmp_path):
    res = CliRunner().invoke(main, ["fold", "--polygon", "6", "--out", str(tmp_path)] + args)
    assert res.exit_code == 2 and message in res.output, res.output
    # the message names the option the user typed, not the Python field behind it
    assert "ContactOptions" not in res.output and "barrier_width" not in res.output


def test_validate_is_a_check_that_passes_and_fails(monkeypatch):
    res = run(["validate"])
    assert res.exit_code == 0, res.output
    assert max(len(line) for line in res.output.splitlines()) <= 100
    assert " 0 failed" in res.output
    doc = json.loads(run(["validate", "--json"]).output)
    assert doc["summary"]["ok"] and doc["summary"]["fail"] == 0 and doc["summary"]["pass"] > 20
    assert all(r["check"] in ("pass", "info") for r in doc["rows"])
    assert doc["provenance"]["command_line"] == "ringfold validate --json"
    # a wrong folded energy (1 % high: far outside the stated 1e-4) must fail the check, exit 1
    import dataclasses

    import ringfold.studies.validation as validation

    real = validation.summarize

    def wrong(result):
        s = real(result)
        return dataclasses.replace(s, energy_at_pi=None if s.energy_at_pi is None else 1.01 * s.energy_at_pi)

    monkeypatch.setattr(validation, "summarize", wrong)
    res = run(["validate"])
    assert res.exit_code == 1 and "FAIL" in res.output
    assert json.loads(run(["validate", "--json"]).output)["summary"]["ok"] is False


def test_rest_curvature_prestresses_a_coiled_circle_and_is_refused_elsewhere(tmp_path):
    """``--rest-curvature K`` with ``--circle``: the strip rests at ``K / R0`` (the deployed
    ring stores ``alpha L_bar (1 - K)^2 / 2``, here for the coiled straight strip, K = 0);
    with a polygon or a ring file it is an error that names the option to use instead."""
    result = run(["fold", "--circle", "--layers", "2", "--rest-curvature", "0", "--model", "der", "--nodes", "240",
                  "--json", "--no-figures", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert "resting at k1_0 R0 = 0" in data["description"]
    curves = (tmp_path / "curves.csv").read_text().splitlines()
    header, first = curves[0].split(","), curves[1].split(",")
    alpha = data["alpha"]
    assert float(first[header.index("energy_bar")]) == pytest.approx(alpha * 4 * math.pi / 2, rel=1e-3)
    bad = run(["fold", "--rest-curvature", "0.5", "--no-figures"])
    assert bad.exit_code == 2 and "--rest-curvature does not apply with a polygon" in bad.output
    assert "--side-rest" in bad.output


def test_the_console_script_ends_with_the_commands_status_and_its_outputs_complete(tmp_path):
    """``python -m ringfold.cli`` (the console script's ``run``) skips the interpreter's teardown
    after a numerical command: the JSON on stdout and the files are whole, the exit status is
    the command's (0; 2 for a bad value, with the message)."""
    import json
    import subprocess
    import sys

    def cli(*args, **kwargs):
        return subprocess.run([sys.executable, "-m", "ringfold.cli", *args], capture_output=True, text=True,
                              timeout=300, **kwargs)

    done = cli("fold", "--polygon", "6", "--json", "--no-figures", "--out", str(tmp_path / "a"))
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    assert summary["status"] == "completed" and summary["peak_moment"] > 1.0
    assert json.loads((tmp_path / "a" / "summary.json").read_text())["peak_moment"] == summary["peak_moment"]
    bad = cli("fold", "--polygon", "6", "--curvature", "99", "--out", str(tmp_path / "b"))
    assert bad.returncode == 2 and "curvature" in bad.stderr
