"""What a newcomer meets first: the README's examples, default folders, provenance, messages, progress.

Each test runs the real command or reads the real README, so an example that rots or a
message that regresses fails here.
"""

from __future__ import annotations

import datetime
import json
import math
import re
import shlex
from pathlib import Path

import pytest
from click.testing import CliRunner

from ringfold.cli import main

README = Path(__file__).resolve().parents[2] / "README.md"
needs_readme = pytest.mark.skipif(not README.is_file(), reason="the README is read from a source checkout")


def run(args):
    return CliRunner().invoke(main, args, catch_exceptions=False)


def _readme_blocks(language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", README.read_text(encoding="utf-8"), re.S)


# --- the README's examples ------------------------------------------------------------------

@needs_readme
def test_readme_ring_file_example_is_a_closed_ring_that_folds(tmp_path):
    from ringfold import Material, Section, fold, summarize
    from ringfold.ring_file import ring_from_dict
    from ringfold.specs import check_validity

    (block,) = _readme_blocks("json")  # the only example of the format
    ring = ring_from_dict(json.loads(block))  # raises for a chain that does not close
    turning = sum(p.turning for p in ring.pieces) / (2 * math.pi)
    assert turning == pytest.approx(1.0, abs=1e-9)
    check_validity(ring, Section())
    s = summarize(fold(ring, Section(), Material()))
    assert s.status == "completed" and s.state.value == "foldable", s
    # and the command line accepts the same file
    path = tmp_path / "ring.json"
    path.write_text(block)
    res = run(["fold", "--ring-file", str(path), "--json", "--no-figures", "--out", str(tmp_path / "out")])
    assert res.exit_code == 0, res.output
    assert json.loads(res.output)["state"] == "foldable"


@needs_readme
def test_readme_first_block_writes_where_it_says(tmp_path, monkeypatch):
    first = _readme_blocks("bash")[0]
    command = first.split("&&")[-1].strip()
    args = shlex.split(command)
    assert args[:2] == ["ringfold", "fold"] and "--out" in args
    out = Path(args[args.index("--out") + 1])
    monkeypatch.chdir(tmp_path)
    res = run(args[1:] + ["--quiet"])
    assert res.exit_code == 0, res.output
    for name in ("curves.csv", "summary.json", "moment.png", "energy.png", "shapes.png", "snapshots.png"):
        assert (tmp_path / out / name).stat().st_size > 0, name
    summary = json.loads((tmp_path / out / "summary.json").read_text())
    assert summary["provenance"]["command_line"] == "ringfold " + shlex.join(args[1:] + ["--quiet"])


# --- default folders and provenance ------------------------------------------------------------

def test_default_folders_are_per_design_and_never_replace_another(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    base = ["fold", "--polygon", "6", "--no-figures", "--quiet"]
    assert run(base + ["--curvature", "-1.8"]).exit_code == 0
    assert run(base + ["--curvature", "0"]).exit_code == 0
    root = tmp_path / "ringfold-out"
    first = json.loads((root / "6-gon_c-1.8-rod" / "summary.json").read_text())
    assert first["provenance"]["inputs"]["ring_parameters"]["curvature"] == -1.8
    assert json.loads((root / "6-gon_c0-rod" / "summary.json").read_text())["provenance"]["inputs"][
        "ring_parameters"]["curvature"] == 0.0
    # the same ring with another section is another design: it does not replace the first
    assert run(base + ["--curvature", "-1.8", "--thickness", "0.4"]).exit_code == 0
    other = json.loads((root / "6-gon_c-1.8-rod-2" / "summary.json").read_text())
    assert other["provenance"]["inputs"]["thickness_m"] == pytest.approx(0.4e-3)
    assert json.loads((root / "6-gon_c-1.8-rod" / "summary.json").read_text()) == first
    # the same design again reuses its folder
    assert run(base + ["--curvature", "-1.8"]).exit_code == 0
    assert sorted(p.name for p in root.iterdir()) == ["6-gon_c-1.8-rod", "6-gon_c-1.8-rod-2", "6-gon_c0-rod"]
    # an explicit --out holding another design is reused, and the user is told
    res = run(base + ["--curvature", "0", "--out", str(root / "6-gon_c-1.8-rod")])
    assert res.exit_code == 0 and "held the outputs of another design" in res.output


def test_summary_provenance_states_the_inputs(tmp_path):
    res = run(["fold", "--polygon", "6", "--curvature", "-1.8", "--R0", "150", "--E", "70", "--nu", "0.33",
               "--json", "--no-figures", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    printed = json.loads(res.output)["provenance"]
    stored = json.loads((tmp_path / "summary.json").read_text())["provenance"]
    assert printed["inputs"] == stored["inputs"]
    inputs = stored["inputs"]
    assert inputs["R0_m"] == pytest.approx(0.15) and inputs["ring_parameters"]["R0"] == pytest.approx(0.15)
    assert inputs["thickness_m"] == pytest.approx(0.5e-3) and inputs["height_m"] == pytest.approx(2e-3)
    assert inputs["youngs_modulus_Pa"] == pytest.approx(70e9) and inputs["poisson_ratio"] == 0.33
    assert inputs["model"] == "rod" and inputs["model_options"]["type"] == "RodOptions"
    when = datetime.datetime.strptime(stored["created_utc"], "%Y-%m-%dT%H:%M:%SZ")
    assert abs((datetime.datetime.now(datetime.UTC).replace(tzinfo=None) - when).total_seconds()) < 600
    assert stored["command_line"].startswith("ringfold fold --polygon 6 --curvature -1.8 --R0 150")
    from ringfold import __version__

    assert stored["ringfold_version"] == __version__


# --- names that mislead ---------------------------------------------------------------------------

def test_saddle_energy_and_barriers_are_named_for_what_they_are(tmp_path):
    data = json.loads(run(["fold", "--curvature", "-1.8", "--json", "--no-figures", "--out", str(tmp_path)]).output)
    assert "energy_barrier" not in data
    assert data["barrier_to_unfold"] == pytest.approx(data["saddle_energy"] - data["energy_at_pi"], rel=1e-12)
    assert data["barrier_to_fold"] == pytest.approx(data["saddle_energy"], abs=1e-9)  # the flat ring: U = 0
    text = run(["fold", "--curvature", "-1.8", "--no-figures", "--quiet", "--out", str(tmp_path)]).output
    assert "saddle energy" in text and "barrier to unfold" in text and "energy barrier" not in text


@needs_readme
def test_the_eight_is_classified_as_the_readme_says():
    """The "8" is a single loop (turning number 1: its lobes turn one way, its concave waists
    back) whose fold ends in the one straight-line loop turned inside out: `inverts`."""
    from ringfold import Material, Section, fold, summarize
    from ringfold.geometry import eight_ring

    ring = eight_ring()
    assert sum(p.turning for p in ring.pieces) / (2 * math.pi) == pytest.approx(1.0, abs=1e-9)
    s = summarize(fold(ring, Section(), Material()))
    assert s.loops == 1 and s.straight_sides and s.bistable
    # the force-free folded state shifts the curvature by 4 pi / L everywhere: total turning
    # 2 pi - 4 pi = -2 pi, the ring's orientation reversed (inside out), not three loops
    assert s.state.value == "inverts"
    readme = " ".join(README.read_text(encoding="utf-8").split())
    sentence = readme[readme.index("`ringfold fold --eight`"):][:500]
    assert "straight-line loop" in sentence and "`inverts`" in sentence


@pytest.mark.parametrize("args, option, python_name", [
    (["--nu", "0.7"], "--nu 0.7", "poisson_ratio"),
    (["--model", "der", "--nodes", "5"], "--nodes", "DEROptions"),
    (["--curvature", "-3"], "--curvature -3", "curvature -3"),
])
def test_errors_name_the_option_typed(args, option, python_name, tmp_path):
    res = CliRunner().invoke(main, ["fold", "--out", str(tmp_path)] + args)
    assert res.exit_code == 2 and option in res.output, res.output
    assert python_name not in res.output.replace(option, "")


# --- limits and options --------------------------------------------------------------------------

def test_double_layer_circle_folds_into_the_four_covered_circle(tmp_path):
    res = run(["fold", "--circle", "--layers", "2", "--model", "der", "--nodes", "120", "--json", "--no-figures",
               "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    data = json.loads(res.output)
    # exact: packing 1/4 and four loops; 60 nodes a layer measure 0.2506, so 5e-3 is a wide margin
    assert data["loops"] == 4 and data["packing_ratio"] == pytest.approx(0.25, abs=5e-3)
    assert run(["fold", "--circle", "--layers", "2", "--out", str(tmp_path)]).exit_code == 2  # rod: use der


def test_refine_refines_everything_and_converges_the_full_ring(tmp_path):
    def fold(*extra):
        res = run(["fold", "--json", "--no-figures", "--out", str(tmp_path), *extra])
        assert res.exit_code == 0, res.output
        return json.loads(res.output)

    rod = fold()
    coarse, default = fold("--model", "der", "--refine", "0.5"), fold("--model", "der")
    options = coarse["provenance"]["inputs"]["model_options"]
    assert options["nodes"] == 120 and options["max_edge_turning"] == pytest.approx(0.3)  # corners too
    # second order towards the rod model: halving the mesh spacing shrinks the difference
    assert abs(default["peak_moment"] - rod["peak_moment"]) < 0.5 * abs(coarse["peak_moment"] - rod["peak_moment"])
    fine_rod = fold("--refine", "2")["provenance"]["inputs"]["model_options"]
    assert fine_rod["max_step_length"] == pytest.approx(0.025) and fine_rod["max_step_turning"] == pytest.approx(0.05)
    res = CliRunner().invoke(main, ["fold", "--refine", "0.1", "--out", str(tmp_path)])
    assert res.exit_code == 2 and "--refine 0.1 is not allowed" in res.output


@needs_readme
def test_readme_synopsis_lists_every_model():
    synopsis = README.read_text(encoding="utf-8").split("## Command line", 1)[1].split("```")[1]
    assert "--model rod|der|fe" in synopsis and "--refine K" in synopsis


# --- progress on long work -----------------------------------------------------------------------

def test_inverse_shows_progress_unless_quiet():
    runner = CliRunner()
    loud = runner.invoke(main, ["inverse", "--polygon", "6", "--no-packing"])
    assert loud.exit_code == 0, loud.output
    assert len(re.findall(r"^  step +\d+  c = ", loud.stderr, re.M)) >= 5 and "straight-line loops" in loud.stdout
    quiet = runner.invoke(main, ["inverse", "--polygon", "6", "--no-packing", "--quiet"])
    assert quiet.exit_code == 0 and quiet.stderr == ""


def test_compare_shows_the_full_ring_fold(tmp_path):
    res = CliRunner().invoke(main, ["compare", "--no-fe", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    assert "full ring" in res.stderr and "rod model" in res.stderr
    doc = json.loads((tmp_path / "comparison.json").read_text())
    assert doc["provenance"]["inputs"]["ring_parameters"]["sides"] == 6
    assert set(doc["provenance"]["computed_by"]) == {"rod", "der"}
    quiet = CliRunner().invoke(main, ["compare", "--no-fe", "--quiet", "--out", str(tmp_path)])
    assert quiet.exit_code == 0 and quiet.stderr == ""
