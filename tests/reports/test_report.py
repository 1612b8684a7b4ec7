"""Study figures (content, not pixels), the report's table in three formats, and the HTML
report in a real headless browser."""

from __future__ import annotations

import csv
import json
import math
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure

from tests.support import LABELS, reduced_run
from ringfold import analysis, report
from ringfold.plotting import study as study_plots
from ringfold.plotting import find_artists
from ringfold.plotting.style import PATH_SUBDIVISIONS, plane_outline
from ringfold.results import Model

CHROMIUM = Path("/usr/bin/chromium")

#: Panel and legend names of the reduced study's cases: the curvatures run, in mathtext.
TITLES = [f"${label}$" for label in LABELS]


@pytest.fixture(scope="module")
def computed(tmp_path_factory):
    return reduced_run(tmp_path_factory)


@pytest.fixture(scope="module")
def run(computed):
    return computed[0]


@pytest.fixture(scope="module")
def written(computed, tmp_path_factory):
    """The full report of the reduced study, written once (figures, 2 short animations, views)."""
    run, out = computed
    folder = tmp_path_factory.mktemp("report")
    shutil.copytree(out / "cache", folder / "cache")
    return report.write_report(run, folder, workers=1, animation_frames=8)


# --- figures ---------------------------------------------------------------------------

def test_curves_overlay_both_models_with_one_colour_per_ring(run):
    for quantity, column in (("moment", "moment_bar"), ("energy", "energy_bar")):
        fig = study_plots.plot_curves(run, quantity)
        assert isinstance(fig, Figure)
        (ax,) = fig.axes
        rod = find_artists(ax, f"{quantity}-rod")
        der = find_artists(ax, f"{quantity}-der")
        assert len(rod) == len(der) == len(LABELS)
        for label, r_line, d_line in zip(LABELS, rod, der):
            for line, model in ((r_line, Model.ROD), (d_line, Model.DER)):
                result = run.result(label, model)
                # the Hermite-densified curve passes through every path point
                np.testing.assert_array_equal(line.get_xdata()[::PATH_SUBDIVISIONS], result.path.theta)
                np.testing.assert_array_equal(line.get_ydata()[::PATH_SUBDIVISIONS], getattr(result.path, column))
            assert r_line.get_color() == d_line.get_color()
            assert r_line.get_linestyle() == "-" and d_line.get_linestyle() == "--"
        assert rod[0].get_color() != rod[1].get_color()
        assert r"\theta" in ax.get_xlabel()
        assert (r"\bar M" if quantity == "moment" else r"\bar U") in ax.get_ylabel()
        assert ax.get_xlim() == pytest.approx((0.0, math.pi))
        legend = [t.get_text() for t in ax.get_legend().get_texts()]
        assert legend == [*TITLES, "Kirchhoff rod", "full-ring rod"]
    # data ranges: the moment peaks between 1 and 2 and the energy ends near U(pi) = 8 pi^2 alpha R0/L
    ax = study_plots.plot_curves(run, "energy").axes[0]
    for line, label in zip(find_artists(ax, "energy-rod"), LABELS):
        exact = analysis.summarize(run.result(label, Model.ROD)).energy_at_pi_force_free
        assert line.get_ydata()[-1] == pytest.approx(exact, rel=1e-4)


def test_moment_energy_figure_has_two_labelled_panels_and_one_legend(run):
    fig = study_plots.plot_moment_energy(run)
    ax_m, ax_u = fig.axes
    assert ax_m.get_title(loc="left") == "(a)" and ax_u.get_title(loc="left") == "(b)"
    assert len(find_artists(ax_m, "moment-rod")) == 2 and len(find_artists(ax_u, "energy-der")) == 2
    assert ax_m.get_legend() is None and ax_u.get_legend() is None
    (legend,) = fig.legends
    assert [t.get_text() for t in legend.get_texts()] == [*TITLES, "Kirchhoff rod", "full-ring rod"]


def test_shape_grid_shows_deployed_and_folded_rings_of_every_case(run):
    fig = study_plots.plot_shape_grid(run)
    axes = np.array(fig.axes).reshape(2, len(LABELS))
    for col, label in enumerate(LABELS):
        top, bottom = axes[:, col]
        assert top.get_title() == TITLES[col]
        (deployed,) = find_artists(top, "deployed")
        rod, der = run.result(label, Model.ROD), run.result(label, Model.DER)
        expected = plane_outline(rod, 0)
        np.testing.assert_array_equal(deployed.get_xdata(), expected[:, 0])
        (f_rod,) = find_artists(bottom, "folded-rod")
        (f_der,) = find_artists(bottom, "folded-der")
        shape = analysis.folded_shape(rod)
        assert bottom.get_title() == f"{shape.loops} loops, {100 * shape.packing_ratio:.1f} %"
        # drawn in the folded plane: the outline is closed and packs well inside the deployed ring
        for line in (f_rod, f_der):
            x, y = line.get_xdata(), line.get_ydata()
            assert (x[0], y[0]) == (x[-1], y[-1])
            assert np.ptp(x) < 0.8 * np.ptp(deployed.get_xdata())
        # the two models reach the same folded shape in the same place of the plane (to the mesh)
        assert np.max(np.abs(f_rod.get_xdata())) == pytest.approx(np.max(np.abs(f_der.get_xdata())), abs=0.02)
    assert len({ax.get_xlim() for ax in axes.flat}) == 1
    assert "deployed" in axes[0, 0].get_ylabel() and "folded" in axes[1, 0].get_ylabel()


def test_packing_against_curvature_with_source_study_values(run):
    ax = study_plots.plot_packing(run).axes[0]
    (rod,) = find_artists(ax, "packing-rod")
    (der,) = find_artists(ax, "packing-der")
    np.testing.assert_array_equal(rod.get_xdata(), [-1.8, 0.0])
    expected = [100 * analysis.folded_shape(run.result(lb, Model.ROD)).packing_ratio for lb in LABELS]
    np.testing.assert_allclose(rod.get_ydata(), expected, rtol=1e-12)
    # README: rod model 5.09 % and 10.79 %
    np.testing.assert_allclose(rod.get_ydata(), [5.09, 10.79], atol=0.01)
    np.testing.assert_allclose(der.get_ydata(), rod.get_ydata(), atol=0.5)
    (stars,) = find_artists(ax, "reported")
    np.testing.assert_allclose(np.column_stack([stars.get_xdata(), stars.get_ydata()]), [[-1.8, 4.1], [0.0, 10.6]])
    assert ax.get_xlabel().startswith("side curvature") and "%" in ax.get_ylabel()
    assert [t.get_text() for t in ax.texts] == ["3", "3"]  # loops of each folded ring


def test_snapshot_grid_rows_per_ring_and_columns_per_angle(run):
    fig = study_plots.plot_snapshot_grid(run)
    head, *rows = fig.subfigs  # the first sub-figure holds the figure's title
    assert head.get_suptitle().startswith(run.study.title) and not head.axes
    assert len(rows) == len(LABELS)
    for sub, title in zip(rows, TITLES):
        assert sub.get_suptitle() == f"{title} (Kirchhoff rod)"
        assert len(sub.axes) == 5 and all(ax.name == "3d" for ax in sub.axes)
        titles = [ax.get_title() for ax in sub.axes]
        assert titles[0] == r"$\theta = 0^\circ$" and titles[-1] == r"$\theta = 180^\circ$"


def test_animation_is_a_gif_following_the_fold(run, tmp_path):
    from PIL import Image, ImageChops

    result = run.result("c = -1.8", Model.ROD)
    path = study_plots.animate_fold(result, tmp_path / "fold.gif", frames=12)
    frames = analysis.frame_indices(result, 12)
    assert frames[0] == 0 and frames[-1] == len(result.path) - 1 and len(set(frames)) == len(frames)
    with Image.open(path) as im:
        assert im.format == "GIF" and im.n_frames == len(frames)
        im.seek(0)
        first = im.convert("RGB")
        im.seek(im.n_frames - 1)
        last = im.convert("RGB")
    assert ImageChops.difference(first, last).getbbox() is not None  # the ring moved
    with pytest.raises(ValueError, match=r"allowed types are \.gif and \.mp4"):
        study_plots.animate_fold(result, tmp_path / "fold.avi")


# --- the table -------------------------------------------------------------------------------

def test_table_rows_carry_both_models_their_difference_and_reported_values(run):
    rows = report.study_table(run)
    assert [r["case"] for r in rows] == list(LABELS)
    for row in rows:
        rod = analysis.summarize(run.result(row["case"], Model.ROD))
        der = analysis.summarize(run.result(row["case"], Model.DER))
        for key in ("peak_moment", "theta_at_peak", "energy_at_pi", "packing_ratio", "loops"):
            assert row[f"rod_{key}"] == getattr(rod, key) and row[f"der_{key}"] == getattr(der, key)
            if key != "loops":
                assert row[f"diff_{key}"] == getattr(der, key) - getattr(rod, key)
        assert row["rod_state"] == "foldable" and row["models_agree"] is True
        assert row["energy_at_pi_exact"] == pytest.approx(rod.energy_at_pi, rel=1e-4)
        assert row["der_stable_at_pi"] is True
        assert row["rel_diff_peak_moment"] == pytest.approx(row["diff_peak_moment"] / rod.peak_moment)
    assert rows[0]["reported_packing_ratio"] == 0.041 and rows[0]["reported_straight_sides"] is True
    assert rows[1]["reported_packing_ratio"] == 0.106 and rows[1]["reported_straight_sides"] is None
    keys = [c.key for c in report.table_columns(run.study)]
    assert "rod_stable_at_pi" not in keys and "der_stable_at_pi" in keys
    # a study with one model has no difference columns
    der_only = report.table_columns(run.study.reduced(models=[Model.DER]))
    assert not any(c.key.startswith("diff_") or c.key.startswith("rod_") for c in der_only)


def test_csv_and_markdown_hold_the_same_table(written, run):
    rows = report.study_table(run)
    cols = report.table_columns(run.study)
    with written.csv.open() as fh:
        table = list(csv.DictReader(fh))
    assert list(table[0]) == [c.key for c in cols]
    for got, row in zip(table, rows):
        assert got["case"] == row["case"]
        assert float(got["rod_packing_ratio"]) == pytest.approx(row["rod_packing_ratio"], rel=1e-9)
        assert float(got["diff_peak_moment"]) == pytest.approx(row["diff_peak_moment"], rel=1e-9, abs=1e-12)
        assert got["rod_loops"] == "3" and got["models_agree"] == "true"
    assert table[1]["reported_straight_sides"] == ""
    text = written.markdown.read_text()
    lines = [ln for ln in text.splitlines() if ln.startswith("|")]
    assert len(lines) == 2 + len(rows)
    assert all(len(re.findall(r"(?<!\\)\|", ln)) == len(cols) + 1 for ln in lines)
    assert "120 nodes per layer" in text
    assert f"{100 * rows[0]['rod_packing_ratio']:.2f} %" in lines[2] and "4.10 %" in lines[2]


def test_report_files_are_self_contained(written, run):
    for path in written.figures.values():
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert set(written.figures) == {"shapes", "curves", "packing", "snapshots"}
    assert set(written.animations) == set(LABELS)
    page = written.html.read_text(encoding="utf-8")
    srcs = re.findall(r'<img src="([^"]{0,40})', page)
    assert len(srcs) == 4 + len(LABELS)
    assert all(s.startswith("data:image/png;base64,") or s.startswith("data:image/gif;base64,") for s in srcs)
    assert not re.search(r'<(script|link|img|iframe)[^>]*\s(src|href)="(https?:)?//', page)
    views = json.loads(re.search(r'<script type="application/json" id="ringfold-views">(.*?)</script>', page,
                                 re.S).group(1))
    assert [v["label"] for v in views] == list(LABELS)
    assert views[0]["models"] == ["Kirchhoff rod", "full-ring rod"] and len(views[0]["frames"]) == report.VIEW_FRAMES
    summaries = json.loads(written.summaries.read_text())
    assert {(s["case"], s["model_used"]) for s in summaries} == {(lb, m) for lb in LABELS for m in ("rod", "der")}
    assert "120 nodes per layer" in page


# --- the browser ---------------------------------------------------------------------------------

@pytest.mark.slow
@pytest.mark.skipif(not CHROMIUM.exists(), reason="Debian's chromium is not installed (apt-get install chromium)")
def test_report_in_headless_chromium(written):
    """Open the report in Chromium: no console errors, no network, every image loads,
    and the slider changes the 3D view to the stored configuration."""
    sync_api = pytest.importorskip("playwright.sync_api")
    errors, requests = [], []
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=[
            "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
            "--disable-component-update", "--disable-sync", "--no-first-run"])
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 900})
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.on("request", lambda r: requests.append(r.url) if not r.url.startswith(("file:", "data:")) else None)
            page.goto(written.html.as_uri())
            page.wait_for_selector(f'body[data-views-ready="{len(LABELS)}"]', timeout=60_000)
            images = page.evaluate("() => Array.from(document.images).map(i => [i.complete, i.naturalWidth])")
            assert len(images) == 4 + len(LABELS)
            assert all(done and width > 0 for done, width in images)
            view = page.locator("#view-0")
            view.scroll_into_view_if_needed()
            assert page.evaluate("() => document.querySelectorAll('#view-0 .gl-container canvas').length") >= 1
            before = view.screenshot()
            stored = json.loads(page.locator("#ringfold-views").text_content())[0]
            page.locator("#slider-0").fill("30")
            assert page.locator("#theta-0").inner_text().startswith(f"θ = {round(math.degrees(stored['thetas'][30]))}°")
            assert view.get_attribute("data-frame") == "30"
            shown = page.evaluate("() => { const d = document.getElementById('view-0').data; "
                                  "return [d[0].x, d[0].y, d[0].z, d[1].z]; }")
            np.testing.assert_array_equal(shown[:3], stored["frames"][30][0])
            np.testing.assert_array_equal(shown[3], stored["frames"][30][1][2])
            assert not np.array_equal(shown[2], stored["frames"][0][0][2])
            page.wait_for_timeout(300)  # let WebGL draw the new frame
            assert view.screenshot() != before
        finally:
            browser.close()
    assert errors == []
    assert requests == []


def test_report_states_the_options_and_version_stored_in_the_results(run):
    import dataclasses

    from ringfold import RodOptions, __version__

    rod_line = next(line for line in report.provenance_lines(run) if line.startswith("Kirchhoff rod model"))
    assert f"RodOptions(max_step_length={RodOptions().max_step_length:g}" in rod_line
    assert f"computed by ringfold {__version__}" in rod_line
    # a result computed with other options, by another version, is reported as it was made,
    # not with today's defaults
    old = run.outcome("c = 0", Model.ROD)
    other = dataclasses.replace(old.result, options=RodOptions(max_step_length=0.025), version="0.0.1")
    changed = dataclasses.replace(run, outcomes=tuple(dataclasses.replace(o, result=other) if o is old else o
                                                      for o in run.outcomes))
    line = next(line for line in report.provenance_lines(changed) if line.startswith("Kirchhoff rod model"))
    assert "max_step_length=0.025" in line and "max_step_length=0.05," in line
    assert "ringfold 0.0.1" in line


def test_report_and_summaries_carry_the_provenance(written, run):
    page = written.html.read_text(encoding="utf-8")
    block = re.search(r'<ul id="provenance">(.*?)</ul>', page, re.S).group(1)
    from ringfold import __version__

    assert f"ringfold {__version__}" in block and re.search(r"<time>\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ</time>", block)
    assert "thickness" in block and "Python API" in block  # written from Python here: no command line
    for s in json.loads(written.summaries.read_text()):
        inputs = s["provenance"]["inputs"]
        case = next(c for c in run.study.cases if c.label == s["case"])
        assert inputs["ring"] == case.ring.description and inputs["model"] == s["model_used"]
        assert inputs["thickness_m"] == pytest.approx(run.study.section.thickness)
