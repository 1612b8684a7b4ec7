"""The designer in headless Chromium: the page refolds to ``ringfold fold``'s numbers, its 3D
view follows the theta slider, a full-ring job shows progress and finishes, a bad ring file
shows the API's error, the stable-states panel lists and draws the API's catalog, and the
page logs no error and asks nothing of any other machine.

The server is ``ringfold serve --port 0`` in a subprocess; Chromium is Debian's
(``/usr/bin/chromium``), driven with playwright-core-style launch options as in
``tests/reports/test_report.py``. The last state of the first test is saved as a
screenshot; with ``RINGFOLD_DOCS_SCREENSHOT=1`` it becomes the documentation's
(``docs/_static/serve.png``).
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np
import pytest

from ringfold import fold
from ringfold.plotting.study import folded_outline
from ringfold.ring_file import RingFileError, ring_from_dict
from ringfold.serve.designs import Design, fold_specs

from .common import BAD_RING_FILE, CSV_RTOL, RTOL, STADIUM, ServerProcess, assert_same, cli_fold, without

CHROMIUM = Path("/usr/bin/chromium")
#: Where the screenshot goes: the documentation's copy only when RINGFOLD_DOCS_SCREENSHOT is set
#: (a test run never rewrites a tracked file), else the test's temporary folder.
DOCS_SCREENSHOT = Path(__file__).resolve().parents[2] / "docs" / "_static" / "serve.png"

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(not CHROMIUM.exists(),
                                 reason="Debian's chromium is not installed (apt-get install chromium)")]


@pytest.fixture(scope="module")
def server():
    process = ServerProcess()
    try:
        process.wait_warm()
        yield process
    finally:
        process.stop()


@pytest.fixture(scope="module")
def browser():
    sync_api = pytest.importorskip("playwright.sync_api")
    with sync_api.sync_playwright() as p:
        chromium = p.chromium.launch(executable_path=str(CHROMIUM), args=[
            "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
            "--disable-component-update", "--disable-sync", "--no-first-run"])
        try:
            yield chromium
        finally:
            chromium.close()


class Session:
    """One page of the designer, with every console error and every request it made."""

    def __init__(self, browser, url: str, origin: str | None = None):
        self.origin = origin or url
        self.errors: list[tuple[str, str]] = []
        self.requests: list[str] = []
        self.page = browser.new_page(viewport={"width": 1400, "height": 1000})
        self.page.on("console", lambda m: self.errors.append((m.text, m.location.get("url", "")))
                     if m.type == "error" else None)
        self.page.on("pageerror", lambda e: self.errors.append((str(e), "")))
        self.page.on("request", lambda r: self.requests.append(r.url))
        self.page.goto(url)
        self.wait_for_analysis()

    def js(self, expression: str):
        return self.page.evaluate(expression)

    def wait_for_analysis(self, condition: str = "true", timeout: float = 60_000) -> None:
        """Until the analysis of the fold on show has arrived (and ``condition`` holds)."""
        self.page.wait_for_function(
            "() => { const p = window.ringfoldPage; return p && p.fold && p.analysis && "
            f"p.analysis.key === p.fold.key && document.body.dataset.analysisKey === p.fold.key && ({condition}); }}",
            timeout=timeout)

    def assert_clean(self, expected_failures: tuple[str, ...] = ()) -> None:
        """No console error but the failed loads of ``expected_failures`` (URL paths the test
        made fail on purpose: Chromium logs every 4xx answer), and no request off this server."""
        # a live request that a newer one superseded is answered 409 by design (how often
        # depends on the machine's speed: a slow fold is superseded more often)
        superseded = ("api/fold", "api/results/")
        unexpected = [(text, url) for text, url in self.errors
                      if not (text.startswith("Failed to load resource: the server responded with a status of 4")
                              and any(url.startswith(self.origin + path.lstrip("/")) for path in expected_failures))
                      and not (text.endswith("status of 409 (Conflict)")
                               and url.startswith(tuple(self.origin + p for p in superseded)))]
        assert unexpected == []
        foreign = [u for u in self.requests if not u.startswith((self.origin, "data:", "blob:"))]
        assert foreign == []
        self.page.close()


SHOWN = """() => {
  const p = window.ringfoldPage, plot = (id) => document.getElementById(id).data;
  const m = plot('moment-plot'), e = plot('energy-plot'), s = plot('shape-plot');
  return {design: p.design, fold: p.fold, summary: p.analysis.summary, folded: p.analysis.folded,
          moment: {x: m[0].x, y: m[0].y, snap: m.length > 1 ? [m[1].x[0], m[1].y[0]] : null},
          energy: {x: e[0].x, y: e[0].y}, shape: {u: s[s.length - 1].x, v: s[s.length - 1].y},
          packing_shown: JSON.parse(document.querySelector('#summary [data-field="packing_ratio"]').dataset.value),
          share: document.getElementById('share-url').value};
}"""


def test_the_curvature_slider_refolds_to_the_numbers_of_ringfold_fold(server, browser, tmp_path):
    session = Session(browser, server.url)
    page = session.page
    before = session.js(SHOWN)
    page.locator("#curvature").fill("-1.3")
    session.wait_for_analysis("p.design.curvature === -1.3")
    shown = session.js(SHOWN)
    design = shown["design"]
    assert design["curvature"] == -1.3 and design["sides"] == 6
    # the page draws exactly what the server sent ...
    curves = shown["fold"]["curves"]
    assert shown["moment"]["x"] == curves["theta"] and shown["moment"]["y"] == curves["moment_bar"]
    assert shown["energy"]["y"] == curves["energy_bar"]
    assert shown["moment"]["snap"] == [shown["summary"]["theta_at_peak"], shown["summary"]["peak_moment"]]
    assert shown["shape"] == {"u": shown["folded"]["u"], "v": shown["folded"]["v"]}
    assert shown["packing_shown"] == shown["summary"]["packing_ratio"]
    # ... which is what ringfold fold computes for that design
    expected_summary, expected_curves = cli_fold(design, tmp_path)
    assert_same(without(shown["summary"], "wall_seconds"), without(expected_summary, "wall_seconds", "provenance"))
    for name, values in expected_curves.items():
        np.testing.assert_allclose(curves[name], values, rtol=CSV_RTOL, atol=1e-12)
    specs = fold_specs(Design(**design))
    outline = folded_outline(fold(specs.ring, specs.section, specs.material))
    np.testing.assert_allclose(shown["folded"]["u"], outline[:, 0], rtol=RTOL, atol=1e-12)
    np.testing.assert_allclose(shown["folded"]["v"], outline[:, 1], rtol=RTOL, atol=1e-12)
    # and it changed: another curve, another folded shape
    assert before["fold"]["curves"]["moment_bar"] != curves["moment_bar"]
    assert before["summary"]["packing_ratio"] != pytest.approx(shown["summary"]["packing_ratio"], rel=1e-3)
    assert len(session.js("() => ringfoldPage.timings")) >= 2
    assert page.locator("#stable-states-button").is_enabled()  # the catalog is offered

    # the 3D view follows the theta slider
    view = session.js("() => ringfoldPage.analysis.view")
    last = len(view["frames"]) - 1
    assert page.locator("#view-plot").get_attribute("data-frame") == str(last)
    page.locator("#theta-slider").fill("20")
    page.wait_for_function("() => document.getElementById('view-plot').dataset.frame === '20'")
    drawn = session.js("() => { const d = document.getElementById('view-plot').data; "
                       "return [d[0].x, d[0].y, d[0].z, d[1].z]; }")
    assert drawn[:3] == view["frames"][20][0] and drawn[3] == view["loading"][20][2]
    assert drawn[2] != view["frames"][last][0][2]
    assert page.locator("#theta-value").inner_text().startswith(f"θ = {round(np.degrees(view['thetas'][20]))}°")
    page.wait_for_timeout(300)  # let WebGL draw the frame before the screenshot
    screenshot = DOCS_SCREENSHOT if os.environ.get("RINGFOLD_DOCS_SCREENSHOT") else tmp_path / "serve.png"
    screenshot.parent.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(screenshot))
    assert screenshot.stat().st_size > 10_000

    # the link restores the design (and the server answers it from its cache)
    assert shown["share"].startswith(server.url + "?")
    other = Session(browser, shown["share"], origin=server.url)
    restored = other.js("() => ({design: ringfoldPage.design, key: ringfoldPage.fold.key, "
                        "cached: ringfoldPage.fold.cached})")
    assert restored == {"design": design, "key": shown["fold"]["key"], "cached": True}
    other.assert_clean()
    session.assert_clean()


def _job_trace(session: Session, timeout: float = 240.0) -> list[tuple[str, float]]:
    """(state, progress bar value) of the job display, every 50 ms until it ends."""
    trace, deadline = [], time.monotonic() + timeout
    while time.monotonic() < deadline:
        state, value = session.js("() => [document.getElementById('job-status').dataset.state, "
                                  "document.getElementById('job-progress').value]")
        trace.append((state, value))
        if state in ("done", "failed", "cancelled"):
            return trace
        time.sleep(0.05)
    raise TimeoutError(f"the job did not end: {trace[-3:]}")


def test_a_full_ring_job_shows_progress_finishes_and_can_be_cancelled(server, browser):
    session = Session(browser, server.url)
    page = session.page
    rod_packing = session.js("() => ringfoldPage.analysis.summary.packing_ratio")
    page.check('input[name="model"][value="der"]')
    page.locator("#nodes").fill("60")
    page.click("#run-job")
    trace = _job_trace(session)
    assert trace[-1] == ("done", 1.0), trace[-5:]
    running = [value for state, value in trace if state == "running"]
    assert running and any(0.0 < v < 1.0 for v in running), trace
    assert running == sorted(running)
    session.wait_for_analysis("p.fold.model === 'der'", timeout=120_000)
    summary = session.js("() => ringfoldPage.analysis.summary")
    assert summary["model"] == "der" and summary["state"] == "foldable"
    assert summary["notes"] and summary["notes"][0].startswith("nodes 60: the full-ring mesh needs")
    # the coarse full ring packs like the rod model (the README: within 0.02 points at 240 nodes)
    assert summary["packing_ratio"] == pytest.approx(rod_packing, abs=0.01)
    assert page.locator("#downloads a[data-file='fold.nc']").get_attribute("href").endswith(
        f"/api/results/{summary and session.js('() => ringfoldPage.fold.key')}/files/fold.nc")
    # a finer job, cancelled while it runs
    page.locator("#nodes").fill("480")
    page.click("#run-job")
    page.wait_for_function("() => document.getElementById('job-status').dataset.state === 'running'")
    page.click("#cancel-job")
    assert _job_trace(session)[-1][0] == "cancelled"
    session.assert_clean()


def test_an_invalid_ring_file_shows_the_apis_error_and_the_page_keeps_working(server, browser):
    session = Session(browser, server.url)
    page = session.page
    with pytest.raises(RingFileError) as info:
        ring_from_dict(BAD_RING_FILE, source="ring file")
    page.select_option("#family", "chain")
    page.set_input_files("#ring-file", files=[{"name": "bad.json", "mimeType": "application/json",
                                               "buffer": json.dumps(BAD_RING_FILE).encode()}])
    page.wait_for_function(f"() => document.getElementById('message').textContent === {json.dumps(str(info.value))}")
    assert page.locator("#message").is_visible()
    # a good file clears the error and folds (the stadium is symmetric: the rod model, live)
    page.set_input_files("#ring-file", files=[{"name": "stadium.json", "mimeType": "application/json",
                                               "buffer": json.dumps(STADIUM).encode()}])
    description = ring_from_dict(STADIUM).description
    session.wait_for_analysis(f"p.fold.description === {json.dumps(description)}")
    assert not page.locator("#message").is_visible()
    assert session.js("() => ringfoldPage.analysis.summary.status") == "completed"
    assert "ring=" in page.locator("#share-url").input_value()  # the link carries the ring file
    session.assert_clean(expected_failures=("/api/ring-file",))


def _post_json(server: ServerProcess, path: str, payload: dict) -> tuple[int, dict]:
    import urllib.error
    import urllib.request

    request = urllib.request.Request(server.url + path.lstrip("/"), data=json.dumps(payload).encode(),
                                     headers={"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(request, timeout=30) as response:
            return response.status, json.loads(response.read())
    except urllib.error.HTTPError as exc:
        return exc.code, json.loads(exc.read())


def test_the_stable_states_panel_lists_and_draws_the_circles_catalog(server, browser):
    """The circle's catalog from the panel's button: as many rows and plots as the API's
    states, each row the API's numbers, stable outlines solid and unstable ones dashed; an
    invalid design then shows the API's error in the panel and the page keeps working."""
    session = Session(browser, server.url)
    page = session.page
    page.select_option("#family", "circle")
    session.wait_for_analysis("p.design.family === 'circle'")
    assert page.locator("#stable-states").get_attribute("aria-disabled") == "false"
    page.click("#stable-states-button")
    page.wait_for_function("() => ['queued', 'running'].includes("
                           "document.getElementById('stable-states-status').dataset.state)")
    assert page.locator("#stable-states-cancel").is_enabled() and page.locator("#stable-states-button").is_disabled()
    # the page marks the panel with the catalog's key once every plot is drawn
    page.wait_for_function("() => window.ringfoldPage.states !== null && "
                           "document.getElementById('stable-states').dataset.key === window.ringfoldPage.states.key",
                           timeout=120_000)
    # the API's catalog of the same design (cached by design: a finished job at once)
    design = session.js("() => ringfoldPage.design")
    code, job = _post_json(server, "/api/stable-states", {"design": design})
    assert code == 202 and job["state"] == "done" and job["message"] == "already computed"
    catalog = server.get_json(job["result"])
    assert session.js("() => ringfoldPage.states.key") == catalog["key"]
    rows = session.js("""() => Array.from(document.querySelectorAll('#stable-states-table tbody tr')).map(r => ({
        index: Number(r.dataset.index), stability: r.dataset.stability, energy: JSON.parse(r.dataset.energy),
        cells: Array.from(r.cells).map(c => c.textContent)}))""")
    assert len(catalog["states"]) >= 3 and len(rows) == len(catalog["states"])
    for row, state in zip(rows, catalog["states"], strict=True):
        assert (row["index"], row["stability"], row["energy"]) == (state["index"], state["stability"],
                                                                   state["energy_bar"])
        shape = "non-planar" if state["loops"] is None else f"{state['loops']} loop" + ("" if state["loops"] == 1
                                                                                        else "s")
        assert row["cells"][1:3] == [shape, state["stability"]]
    assert any(r["cells"][1:3] == ["3 loops", "stable"] for r in rows)
    plots = session.js("""() => Array.from(document.querySelectorAll('#stable-states-plots .state-plot')).map(d => ({
        stability: d.dataset.stability, dash: d.data[0].line.dash, x: d.data[0].x, y: d.data[0].y}))""")
    assert len(plots) == len(catalog["states"])
    dashes = {"stable": "solid", "unstable": "dash", "undecided": "dot"}
    for plot, state in zip(plots, catalog["states"], strict=True):
        assert plot["stability"] == state["stability"] and plot["dash"] == dashes[state["stability"]]
        assert [[x, y] for x, y in zip(plot["x"], plot["y"], strict=True)] == state["outline"]
    assert {p["dash"] for p in plots} >= {"solid", "dash"}
    assert page.locator("#stable-states-status").get_attribute("data-state") == "done"
    assert page.locator("#stable-states-button").is_enabled() and page.locator("#stable-states-cancel").is_disabled()
    assert not page.locator("#stable-states-error").is_visible()

    # an invalid design: the API's message in the panel, the list kept (marked stale), the page working
    page.locator("#thickness").fill("50")
    page.wait_for_function("() => !document.getElementById('message').hidden")
    assert page.locator("#stable-states").get_attribute("data-stale") == "true"
    page.click("#stable-states-button")
    page.wait_for_function("() => !document.getElementById('stable-states-error').hidden")
    # the page keeps h / t: the height follows the thickness
    aspect = design["height"] / design["thickness"]
    code, refused = _post_json(server, "/api/stable-states",
                               {"design": {**design, "thickness": 50.0, "height": round(50.0 * aspect, 9)}})
    assert code == 422 and page.locator("#stable-states-error").inner_text() == refused["error"]
    assert page.locator("#stable-states-table tbody tr").count() == len(catalog["states"])
    assert page.locator("#stable-states-button").is_enabled()
    page.locator("#thickness").fill(str(design["thickness"]))
    session.wait_for_analysis(f"p.design.thickness === {design['thickness']}")
    assert page.locator("#stable-states").get_attribute("data-stale") == "false"

    # another design's search, cancelled while it runs: the shown list stays, the button comes back
    page.locator("#R0").fill("150")
    session.wait_for_analysis("p.design.R0 === 150")
    page.click("#stable-states-button")
    page.wait_for_function("() => document.getElementById('stable-states-status').dataset.state === 'running'")
    page.click("#stable-states-cancel")
    page.wait_for_function("() => document.getElementById('stable-states-status').dataset.state === 'cancelled'")
    assert page.locator("#stable-states-button").is_enabled() and page.locator("#stable-states-cancel").is_disabled()
    assert session.js("() => ringfoldPage.states.key") == catalog["key"]
    assert page.locator("#stable-states").get_attribute("data-stale") == "true"
    session.assert_clean(expected_failures=("/api/fold", "/api/stable-states"))
