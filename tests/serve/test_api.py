"""The designer's HTTP API through the framework's test client: the command line's numbers,
the API's errors, uploads, the results cache, superseded requests, jobs and their queue, and
the stable-state catalog run as a job."""

from __future__ import annotations

import io
import json
import math
import os
import threading
import time

import numpy as np
import pytest
from fastapi.testclient import TestClient

from ringfold import Material, PolygonRing, Section, fold
from ringfold.der import DEROptions
from ringfold.fold import ModelNotApplicable, check_applicable
from ringfold.io import curves_csv
from ringfold.limits import MAX_INPUT_BYTES
from ringfold.ring_file import RingFileError, ring_from_dict
from ringfold.serve.app import ServeSettings, create_app
from ringfold.serve.designs import Design, fold_specs
from ringfold.specs import check_validity
from ringfold.units import GPA, MM

from .common import BAD_RING_FILE, CSV_RTOL, STADIUM, assert_same, cli_fold, without

LOOPBACK = "http://127.0.0.1"

#: A design away from every default, so that each unit conversion is exercised.
DESIGN = {"family": "polygon", "sides": 6, "curvature": -1.5, "R0": 180.0, "corner_radius": 4.0, "thickness": 0.45,
          "height": 2.5, "E": 150.0, "nu": 0.25, "size": "source", "layers": 1}


def client_for(**settings) -> TestClient:
    return TestClient(create_app(ServeSettings(**settings)), base_url=LOOPBACK)


@pytest.fixture(scope="module")
def client():
    with client_for() as c:
        yield c


def post_json(client, path, payload):
    return client.post(path, content=json.dumps(payload), headers={"Content-Type": "application/json"})


def fold_via_api(test_client, design, **request):
    response = post_json(test_client, "/api/fold", {"design": design, **request})
    assert response.status_code == 200, response.text
    return response.json()


# --- the command line's numbers ------------------------------------------------------------------

@pytest.mark.slow
def test_a_fold_request_returns_the_numbers_of_ringfold_fold(client, tmp_path):
    """The same design through the designer and through ``ringfold fold --json``: every
    summary value, the curves and the notes agree to 1e-9 (wall-clock time aside)."""
    curves = fold_via_api(client, DESIGN)
    analysis = client.get(f"/api/results/{curves['key']}/analysis").json()
    expected_summary, expected_curves = cli_fold(DESIGN, tmp_path)
    assert_same(without(analysis["summary"], "wall_seconds"), without(expected_summary, "wall_seconds", "provenance"))
    for name, values in expected_curves.items():
        np.testing.assert_allclose(curves["curves"][name], values, rtol=CSV_RTOL, atol=1e-12)
    assert curves["description"] == expected_summary["description"]
    assert curves["snapping_point"]["moment_bar"] == analysis["summary"]["peak_moment"]
    assert curves["snapping_point"]["theta"] == analysis["summary"]["theta_at_peak"]


def test_designs_become_the_command_lines_specifications():
    """The server builds the same frozen specifications as ``ringfold fold`` from the same values."""
    from ringfold.cli.build import RingValues, build_specs

    for values in (DESIGN, {**DESIGN, "sides": 8, "curvature": 2.0, "size": "length"},
                   {**DESIGN, "layers": 2, "curvature": -1.0, "sides": 4}):
        specs = fold_specs(Design(**values), "der")
        ring_values = {k: v for k, v in values.items() if k not in ("family",)}
        assert (specs.ring, specs.section, specs.material) == build_specs(RingValues(**ring_values))
    circle = fold_specs(Design(family="circle", R0=150.0))
    assert (circle.ring, circle.section, circle.material) == build_specs(RingValues(circle=True, R0=150.0))
    eight = fold_specs(Design(family="eight"))
    assert eight.ring == build_specs(RingValues(eight=True))[0]


# --- errors: the API's messages -------------------------------------------------------------------------

def _message_of(make) -> str:
    with pytest.raises(ValueError) as info:
        make()
    return str(info.value)


def _not_applicable_message() -> str:
    with pytest.raises(ModelNotApplicable) as info:
        check_applicable(_ring(sides=5), "rod")
    return info.value.advice("choose the full-ring model (it runs as a job)")


def _ring(sides=6, curvature=-1.5):
    """DESIGN's ring in SI units (R0 = 180 mm, rc = 4 mm)."""
    return PolygonRing(sides, curvature, 180 * MM, 4 * MM)


INVALID = [
    ({"curvature": -2.5}, lambda: _message_of(lambda: _ring(curvature=-2.5))),
    ({"sides": 5}, _not_applicable_message),
    ({"thickness": 50.0}, lambda: _message_of(lambda: check_validity(_ring(), Section(50 * MM, 2.5 * MM)))),
    ({"nu": 0.5}, lambda: _message_of(lambda: Material(150 * GPA, 0.5))),
    ({"R0": 1e20}, lambda: "R0 1e+20 mm is outside the allowed range [1e-06, 1e+09] mm"),
    ({"E": 0.0}, lambda: "E 0.0 GPa is outside the allowed range [1e-09, 10000] GPa"),
    ({"corner_radius": 300.0}, lambda: "corner_radius 300 mm is not allowed: it must lie in (0, R0 = 180 mm]"),
    ({"sides": 2}, lambda: "sides 2 is not allowed: a polygon has an integer number of sides in [3, 1000]"),
    ({"layers": 3}, lambda: "layers 3 is not allowed: coiled rings are loaded at corner A of each layer, defined "
                            "for 1 and 2 layers"),
    ({"sides": 6.5}, lambda: "design.sides = 6.5: Input should be a valid integer"),
    ({"curvature": "steep"}, lambda: "design.curvature = 'steep': Input should be a valid number"),
    ({"colour": "red"}, lambda: "unknown field 'design.colour'"),
    ({"family": "chain"}, lambda: "family 'chain' needs ring_file: upload a ring file"),
]


@pytest.mark.parametrize("change, message", INVALID, ids=[next(iter(c)) + "=" + str(next(iter(c.values())))
                                                          for c, _ in INVALID])
def test_an_invalid_design_is_422_with_the_apis_message(client, change, message):
    response = post_json(client, "/api/fold", {"design": {**DESIGN, **change}})
    assert response.status_code == 422
    assert response.json()["error"] == message()


def test_a_rod_only_refusal_hints_at_the_full_ring_and_the_server_keeps_working(client):
    response = post_json(client, "/api/fold", {"design": {**DESIGN, "sides": 7}})
    assert response.status_code == 422 and response.json()["hint"] == "full ring"
    assert fold_via_api(client, DESIGN)["status"] == "completed"


def test_a_live_refold_too_slow_for_the_slider_is_refused_with_the_cost_estimate(client):
    response = post_json(client, "/api/fold", {"design": {**DESIGN, "sides": 120, "curvature": 0.0,
                                                          "corner_radius": 1.0}})
    assert response.status_code == 422
    body = response.json()
    assert "would take about" in body["error"] and "beyond the limit of 2 s" in body["error"]
    assert body["hint"] == "run it as a job"


def test_malformed_requests(client):
    bad_json = client.post("/api/fold", content=b"{", headers={"Content-Type": "application/json"})
    assert bad_json.status_code == 422 and bad_json.json()["error"].startswith("the fold request: not valid JSON")
    not_json = client.post("/api/fold", content=json.dumps({"design": DESIGN}), headers={"Content-Type": "text/plain"})
    assert not_json.status_code == 415  # a foreign page cannot post without a CORS preflight
    huge = client.post("/api/fold", content=b" " * (2 * MAX_INPUT_BYTES + 1),
                       headers={"Content-Type": "application/json"})
    assert huge.status_code == 413
    assert post_json(client, "/api/fold", {"design": DESIGN, "seq": -1}).status_code == 422
    assert post_json(client, "/api/fold", {"design": DESIGN, "client": "../etc"}).status_code == 422
    assert client.get("/api/range?sides=two").status_code == 422
    assert client.get("/api/range?sides=6&size=huge").json()["error"].startswith("size 'huge' is not allowed")


# --- ring files ------------------------------------------------------------------------------------------

def upload(client, data: bytes):
    return client.post("/api/ring-file", content=data, headers={"Content-Type": "application/json"})


def test_a_ring_file_is_parsed_and_folds(client):
    response = upload(client, json.dumps(STADIUM).encode())
    assert response.status_code == 200, response.text
    body = response.json()
    ring = ring_from_dict(STADIUM)
    assert body["ring_file"] == STADIUM and body["description"] == ring.description
    assert body["models"] == ["rod", "der"] and body["symmetric"] is True
    # the page then folds the design with the parsed file: the same ring as the Python API's
    folded = fold_via_api(client, {**DESIGN, "family": "chain", "ring_file": body["ring_file"]})
    assert folded["description"] == ring.description and folded["status"] == "completed"
    assert folded["key"] == fold_specs(Design(**{**DESIGN, "family": "chain", "ring_file": STADIUM})).key


def test_ring_file_uploads_are_size_limited_and_checked(client):
    with pytest.raises(RingFileError) as info:
        ring_from_dict(BAD_RING_FILE, source="ring file")
    schema = upload(client, json.dumps(BAD_RING_FILE).encode())
    assert schema.status_code == 422 and schema.json()["error"] == str(info.value)
    assert "pieces[0].arc.angle = 36000 must be at most 360" in schema.json()["error"]
    malformed = upload(client, b'{"pieces": [')
    assert malformed.status_code == 422 and malformed.json()["error"].startswith("the ring file: not valid JSON")
    assert upload(client, b"\xff\xfe{}").json()["error"] == "the ring file is not UTF-8 text (byte 0)"
    assert "NUL" in upload(client, b'{"name": "a\x00"}').json()["error"]
    # exactly the limit is read; one byte more is refused before parsing
    text = json.dumps(STADIUM).encode()
    at_limit = text + b" " * (MAX_INPUT_BYTES - len(text))
    assert upload(client, at_limit).status_code == 200
    too_large = upload(client, at_limit + b" ")
    assert too_large.status_code == 413
    assert too_large.json()["error"] == (f"the ring file has {MAX_INPUT_BYTES + 1} bytes; at most {MAX_INPUT_BYTES} "
                                         "are read")
    nested = upload(client, b"[" * 100_000 + b"]" * 100_000)
    assert nested.status_code == 422 and "nested too deeply" in nested.json()["error"]


def test_no_client_path_touches_the_disk(client, tmp_path, monkeypatch):
    """A ring file names no path the server opens: a 'path' in the body is just an unknown key."""
    monkeypatch.chdir(tmp_path)
    response = upload(client, json.dumps({**STADIUM, "path": "/etc/passwd"}).encode())
    assert response.status_code == 422 and "unknown key 'path'" in response.json()["error"]
    fold_via_api(client, {**DESIGN, "curvature": -1.4})
    client.get(f"/api/results/{fold_via_api(client, DESIGN)['key']}/files/summary.json")
    assert list(tmp_path.iterdir()) == []  # downloads are made in memory


# --- the cache and superseded requests ---------------------------------------------------------------------

def test_the_cache_answers_a_returning_design_and_evicts_the_least_recently_used():
    with client_for(cache_size=2, warm=False) as client:
        designs = [{**DESIGN, "curvature": c} for c in (-1.5, -1.0, 0.5)]
        first = fold_via_api(client, designs[0])
        again = fold_via_api(client, designs[0])
        assert first["cached"] is False and again["cached"] is True
        assert again["key"] == first["key"] and again["curves"] == first["curves"]
        second = fold_via_api(client, designs[1])
        fold_via_api(client, designs[0])  # used again: now the most recent
        third = fold_via_api(client, designs[2])  # evicts designs[1], the least recently used
        assert fold_via_api(client, designs[0])["cached"] is True
        assert client.get(f"/api/results/{third['key']}").status_code == 200
        gone = client.get(f"/api/results/{second['key']}/analysis")
        assert gone.status_code == 404 and "fold the design again" in gone.json()["error"]
        assert fold_via_api(client, designs[1])["cached"] is False
        stats = client.get("/api/status").json()
        assert stats["folded"] == 4 and stats["cache"]["live"] == 2


def test_a_newer_request_of_the_same_page_supersedes_an_older_one():
    """Two requests of one page wait behind a busy worker; when it frees, the older one is
    dropped before any work (409) and only the newer one is folded."""
    with client_for(live_workers=1, warm=False) as client:
        live = client.app.state.live
        gate = threading.Event()
        live.executor.submit(gate.wait)  # the only worker is busy
        answers = {}

        def send(seq, curvature):
            answers[seq] = post_json(client, "/api/fold", {"design": {**DESIGN, "curvature": curvature},
                                                          "client": "page-1", "seq": seq})

        threads = [threading.Thread(target=send, args=(seq, c)) for seq, c in ((1, -1.2), (2, -1.1))]
        for t in threads:
            t.start()
        deadline = time.monotonic() + 30
        # both requests queued behind the busy worker (the executor's queue is private: a test's view)
        while live.executor._work_queue.qsize() < 2 and time.monotonic() < deadline:
            time.sleep(0.01)
        gate.set()
        for t in threads:
            t.join(timeout=60)
        assert answers[1].status_code == 409
        assert answers[1].json()["superseded"] is True and answers[1].json()["latest"] == 2
        assert answers[2].status_code == 200 and answers[2].json()["design"]["curvature"] == -1.1
        assert live.folded == 1 and live.superseded == 1
        # another page is not affected by page-1's counter
        assert fold_via_api(client, DESIGN, client="page-2", seq=0)["status"] == "completed"
        # an analysis asked for by an outdated request is dropped too
        key = answers[2].json()["key"]
        assert client.get(f"/api/results/{key}/analysis?client=page-1&seq=1").status_code == 409
        assert client.get(f"/api/results/{key}/analysis?client=page-1&seq=2").status_code == 200


# --- results, downloads, the page -----------------------------------------------------------------------------

def test_downloads_are_the_files_of_ringfold_fold_made_in_memory(client):
    import xarray as xr

    key = fold_via_api(client, DESIGN)["key"]
    result = client.app.state.cache.get(key).result
    analysis = client.get(f"/api/results/{key}/analysis").json()
    files = {}
    for name in ("summary.json", "curves.csv", "fold.nc", "moment.png", "energy.png", "shapes.png", "snapshots.png",
                 "report.png"):
        response = client.get(f"/api/results/{key}/files/{name}")
        assert response.status_code == 200, (name, response.text)
        assert response.headers["content-disposition"] == f'attachment; filename="ringfold-rod-{key[:8]}-{name}"'
        files[name] = response.content
    downloaded = json.loads(files["summary.json"])
    assert without(downloaded, "provenance") == analysis["summary"]
    # the file says what made it: the design's inputs and the designer, from the Python API (no command line)
    assert downloaded["provenance"]["inputs"]["ring"] == result.ring.description
    assert downloaded["provenance"]["written_by"].startswith("ringfold serve")
    assert files["curves.csv"].decode() == curves_csv(result)
    with xr.open_dataset(io.BytesIO(files["fold.nc"]), engine="h5netcdf") as ds:
        np.testing.assert_array_equal(ds["theta"].values, result.path.theta)
        np.testing.assert_array_equal(ds["centreline"].values[-1], result.points[-1])
    for name in ("moment.png", "energy.png", "shapes.png", "snapshots.png", "report.png"):
        assert files[name][:8] == b"\x89PNG\r\n\x1a\n"
    assert client.get(f"/api/results/{key}/files/evil.sh").status_code == 404
    assert client.get("/api/results/not-a-key/files/summary.json").status_code == 404


def test_the_analysis_carries_the_summarys_nulls_with_their_reasons(client):
    """A quantity the path does not support is null, with the reason (the rod model computes
    no Hessian eigenvalues: ``min_lowest_eigenvalue``)."""
    from ringfold import summarize

    key = fold_via_api(client, DESIGN)["key"]
    expected = summarize(client.app.state.cache.get(key).result)
    summary = client.get(f"/api/results/{key}/analysis").json()["summary"]
    assert expected.null_reasons and summary["null_reasons"] == expected.null_reasons
    for field in expected.null_reasons:
        assert summary.get(field, summary["extra"].get(field)) is None, field


def test_the_page_and_plotly_are_served_from_this_machine(client):
    from plotly.offline import get_plotlyjs

    page = client.get("/")
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    html = page.text
    assert "//" not in "".join(part.split('"')[0] for part in html.split('src="')[1:])
    assert "connect-src 'self'" in page.headers["content-security-policy"]
    assert client.get("/vendor/plotly.min.js").content == get_plotlyjs().encode()
    assert client.get("/static/app.js").status_code == 200
    assert client.get("/static/../app.py").status_code == 404
    # a request naming another host (DNS rebinding) is refused
    assert client.get("/api/status", headers={"Host": "attacker.example"}).status_code == 400


def test_status_and_the_curvature_slider_ends(client):
    status = client.get("/api/status").json()
    assert set(status) >= {"warm", "version", "jobs", "cache", "features", "limits"}
    assert status["limits"]["max_input_bytes"] == MAX_INPUT_BYTES
    assert status["features"]["stable_states"] is True  # the panel runs catalogs
    assert status["features"]["states_catalog"] is True
    end = client.get("/api/range?sides=6").json()
    assert end["low"] == pytest.approx(-2 * math.pi / 3) and end["slider_low"] == -2.094
    assert end["slider_high"] == 3.0
    octagon = client.get("/api/range?sides=8").json()
    assert octagon["slider_low"] == -3.078 and octagon["slider_high"] == 3.613


@pytest.mark.parametrize("size", ["source", "length", "circumradius"])
def test_the_slider_ends_are_accepted_and_within_one_step_of_the_range(size):
    from ringfold.serve.designs import slider_range

    for sides in range(3, 25):
        r = slider_range(sides, size)
        for end, limit in ((r["slider_low"], r["low"]), (r["slider_high"], r["high"])):
            assert abs(end - limit) < r["step"]
            assert round(end / r["step"]) * r["step"] == pytest.approx(end, abs=1e-12)
            PolygonRing(sides, end, size=size)  # accepted: raises otherwise


def test_get_stable_states_points_to_post_and_is_501_without_ringfold_states(client, monkeypatch):
    response = client.get("/api/stable-states")
    assert response.status_code == 405 and response.headers["allow"] == "POST"
    assert "start it with POST /api/stable-states" in response.json()["error"]
    import ringfold.serve.app as app_module

    monkeypatch.setattr(app_module, "states_available", lambda: False)
    assert client.get("/api/status").json()["features"]["stable_states"] is False
    missing = post_json(client, "/api/stable-states", {"design": DESIGN})
    assert missing.status_code == 501 and "ringfold.states" in missing.json()["error"]


# --- jobs -------------------------------------------------------------------------------------------------------

def wait_for(client, job_id, states, timeout=180.0):
    deadline = time.monotonic() + timeout
    seen = []
    while time.monotonic() < deadline:
        job = client.get(f"/api/jobs/{job_id}").json()
        seen.append(job)
        if job["state"] in states:
            return job, seen
        time.sleep(0.05)
    raise TimeoutError(f"job {job_id} stayed {seen[-1]['state']}")


@pytest.mark.slow
def test_a_full_ring_job_reports_progress_and_ends_with_the_apis_fold():
    design = {**DESIGN, "curvature": -1.8}
    with client_for(warm=False) as client:
        response = post_json(client, "/api/jobs", {"design": design, "model": "der", "nodes": 60})
        assert response.status_code == 202, response.text
        job, seen = wait_for(client, response.json()["id"], ("done", "failed"))
        assert job["state"] == "done", job
        progress = [j["progress"] for j in seen if j["state"] == "running"]
        assert progress == sorted(progress) and job["progress"] == 1.0
        assert any(0.0 < p < 1.0 for p in progress), progress
        curves = client.get(f"/api/results/{job['key']}").json()
        summary = client.get(f"/api/results/{job['key']}/analysis").json()["summary"]
    specs = fold_specs(Design(**design), "der", DEROptions(nodes=60))
    assert job["key"] == specs.key
    expected = fold(specs.ring, specs.section, specs.material, options=specs.options)
    np.testing.assert_allclose(curves["curves"]["moment_bar"], expected.path.moment_bar, rtol=1e-9, atol=1e-12)
    from ringfold import summarize

    reference = json.loads(json.dumps(summarize(expected).to_dict()))
    # the mesh needs more than 60 nodes: said, not silent (as ringfold fold --nodes 60 says it)
    assert summary.pop("notes") == [f"nodes 60: the full-ring mesh needs {expected.model_data['nodes']} nodes (a node "
                                    "at every joint and at most 0.15 rad of natural turning per edge in the corners); "
                                    f"used {expected.model_data['nodes']}"]
    assert_same(without(summary, "wall_seconds"), without(reference, "wall_seconds"))


@pytest.mark.slow
def test_the_queue_is_bounded_and_jobs_cancel():
    """One slot and one waiting place: a third job is 429; a waiting job leaves the line, a
    running one's worker process is terminated; the same design joins its running job."""
    designs = [{**DESIGN, "curvature": c} for c in (-1.8, -1.0, 0.0)]
    with client_for(max_running_jobs=1, max_waiting_jobs=1, warm=False) as client:
        first = post_json(client, "/api/jobs", {"design": designs[0], "model": "der"}).json()
        second = post_json(client, "/api/jobs", {"design": designs[1], "model": "der"}).json()
        assert second["state"] == "queued" and second["position"] == 1
        full = post_json(client, "/api/jobs", {"design": designs[2], "model": "der"})
        assert full.status_code == 429
        assert full.json()["error"] == ("the job queue is full (1 running, 1 waiting): wait for a job to finish or "
                                        "cancel one")
        assert post_json(client, "/api/jobs", {"design": designs[0], "model": "der"}).json()["id"] == first["id"]
        assert client.delete(f"/api/jobs/{second['id']}").json()["state"] == "cancelled"
        third = post_json(client, "/api/jobs", {"design": designs[2], "model": "der"})
        assert third.status_code == 202  # the cancelled job freed its place
        running, _ = wait_for(client, first["id"], ("running",))
        job = client.app.state.jobs.get(first["id"])
        deadline = time.monotonic() + 60
        while (job._pool is None or not job._pool._processes) and time.monotonic() < deadline:
            time.sleep(0.05)
        pids = list(job._pool._processes)
        assert pids
        cancelled = client.delete(f"/api/jobs/{first['id']}").json()
        assert cancelled["state"] == "cancelled" and cancelled["key"] is None
        for pid in pids:
            with pytest.raises(ProcessLookupError):
                os.kill(pid, 0)  # terminated and reaped
        assert client.get(f"/api/results/{fold_specs(Design(**designs[0]), 'der').key}").status_code == 404
        started, _ = wait_for(client, third.json()["id"], ("running", "done"))
        assert client.delete(f"/api/jobs/{third.json()['id']}").json()["state"] in ("cancelled", "done")
        assert client.get("/api/jobs/no-such-job").status_code == 404


def test_job_requests_are_validated(client):
    rod_nodes = post_json(client, "/api/jobs", {"design": DESIGN, "model": "rod", "nodes": 100})
    assert rod_nodes.status_code == 422
    assert rod_nodes.json()["error"] == ("nodes, perturbation and contact apply to the full-ring model: choose model "
                                         "'der'")
    few = post_json(client, "/api/jobs", {"design": DESIGN, "model": "der", "nodes": 5})
    assert few.json()["error"] == ("nodes 5 is not allowed: the full-ring mesh takes an integer number of nodes in "
                                   "[12, 20000]")
    fe = post_json(client, "/api/jobs", {"design": DESIGN, "model": "fe"})
    assert fe.status_code == 422 and fe.json()["error"].startswith("model = 'fe'")


# --- stable states ----------------------------------------------------------------------------------------------

CIRCLE = {"family": "circle"}


def _states_specs(design: dict, model: str = "auto", max_loops: int = 5):
    """The specifications of a catalog request, as the server makes them."""
    from ringfold.serve.designs import StatesRequest, states_specs

    return states_specs(StatesRequest(design=Design(**design), model=model, max_loops=max_loops))


def _states_reference(design: dict, model: str = "auto", max_loops: int = 5):
    """The specifications of a catalog request and the Python API's catalog of them."""
    from ringfold.states.catalog import state_catalog

    specs = _states_specs(design, model, max_loops)
    return specs, state_catalog(specs.ring, specs.section, specs.material, models=specs.models,
                                max_loops=specs.max_loops)


@pytest.fixture(scope="module")
def circle_states():
    """The circle's catalog through the API (its job's trace and payload, a second request),
    and the Python API's catalog of the same specifications."""
    with client_for(warm=False) as c:
        response = post_json(c, "/api/stable-states", {"design": CIRCLE})
        assert response.status_code == 202, response.text
        submitted = response.json()
        job, seen = wait_for(c, submitted["id"], ("done", "failed", "cancelled"))
        assert job["state"] == "done", job
        payload = c.get(job["result"])
        assert payload.status_code == 200, payload.text
        again = post_json(c, "/api/stable-states", {"design": CIRCLE}).json()
        as_fold = c.get(f"/api/results/{job['key']}")
    specs, catalog = _states_reference(CIRCLE)
    return {"submitted": submitted, "seen": seen, "job": job, "payload": payload.json(), "again": again,
            "as_fold": as_fold, "specs": specs, "catalog": catalog}


@pytest.mark.slow
def test_the_circles_catalog_job_has_the_stable_three_covered_circle(circle_states):
    """The stable three-loop state of the circle has the rod energy of the three-covered circle,
    8 pi^2 alpha / L_bar (SPEC 8), and the job went queued -> running (no fraction) -> done."""
    from ringfold.section import Stiffness

    specs, payload, job = circle_states["specs"], circle_states["payload"], circle_states["job"]
    stiffness = Stiffness(specs.section, specs.material)
    L_bar = specs.ring.length / specs.ring.R0
    assert L_bar == pytest.approx(2 * math.pi, rel=1e-12)
    three = [st for st in payload["states"] if st["loops"] == 3 and st["stability"] == "stable"]
    assert len(three) == 1, [st["label"] for st in payload["states"]]
    assert math.isclose(three[0]["energies_by_model"]["rod"], 8 * math.pi**2 * stiffness.alpha / L_bar, rel_tol=1e-6)
    assert three[0]["index"] in payload["stable"]
    # the job: a catalog of the circle by both models, through the job machinery
    assert circle_states["submitted"]["kind"] == "states" and circle_states["submitted"]["state"] in ("queued",
                                                                                                      "running")
    assert job["models"] == ["rod", "der"] == payload["models"] and job["key"] == specs.key == payload["key"]
    assert job["result"] == f"/api/stable-states/{specs.key}" and job["progress"] == 1.0
    running = [j for j in circle_states["seen"] if j["state"] == "running"]
    assert running and all(j["progress"] is None for j in running)  # the catalog reports no fraction
    assert job["message"].startswith(f"{len(payload['states'])} state(s), {len(payload['stable'])} stable")
    # cached by design: asking again is a finished job at once, with the same result
    again = circle_states["again"]
    assert again["state"] == "done" and again["message"] == "already computed" and again["key"] == job["key"]
    assert again["id"] != job["id"]
    # a catalog's key is no fold's
    assert circle_states["as_fold"].status_code == 404
    assert f"GET /api/stable-states/{job['key']}" in circle_states["as_fold"].json()["error"]


@pytest.mark.slow
def test_the_catalog_payload_is_the_python_apis_catalog_with_outlines(circle_states):
    """Every state of the payload equals ``state_catalog(...).to_dict()`` of the same
    specifications (numbers to 1e-9), and its outline is the state's folded outline in its
    own plane, thinned to at most 400 points."""
    from ringfold.plotting.study import folded_outline

    payload, catalog = circle_states["payload"], circle_states["catalog"]
    expected = json.loads(json.dumps(catalog.to_dict()))
    outlines = [st.pop("outline") for st in payload["states"]]
    assert len(payload["states"]) == len(expected["states"]) >= 3
    assert_same(payload["states"], expected["states"], rtol=1e-9, where="states")
    assert_same(without(payload, "seconds", "key", "models", "max_loops", "states"),
                without(expected, "seconds", "states"), rtol=1e-9)
    assert payload["max_loops"] == 5
    for k, (outline, state) in enumerate(zip(outlines, catalog.states, strict=True)):
        full = folded_outline(state.configuration, 0)
        assert 100 <= len(outline) <= 400 < len(full), (k, len(outline))
        assert outline[0] == outline[-1]
        step = (len(full) - 1) // (len(outline) - 1)
        np.testing.assert_allclose(np.array(outline), np.vstack([full[:-1:step], full[:1]]), rtol=0, atol=1e-6)


STATES_INVALID = [(change, message) for change, message in INVALID if change != {"sides": 5}]


@pytest.mark.parametrize("change, message", STATES_INVALID,
                         ids=[next(iter(c)) + "=" + str(next(iter(c.values()))) for c, _ in STATES_INVALID])
def test_an_invalid_design_is_refused_by_the_catalog_with_the_apis_message(client, change, message):
    """The same 422 and message as a fold's; no job starts."""
    before = client.get("/api/status").json()["jobs"]
    response = post_json(client, "/api/stable-states", {"design": {**DESIGN, **change}})
    assert response.status_code == 422
    assert response.json()["error"] == message()
    assert response.json()["error"] == post_json(client, "/api/fold", {"design": {**DESIGN, **change}}).json()["error"]
    assert client.get("/api/status").json()["jobs"] == before


def test_catalog_requests_are_validated(client):
    loops = post_json(client, "/api/stable-states", {"design": DESIGN, "max_loops": 12})
    assert loops.status_code == 422
    assert loops.json()["error"] == ("max_loops 12 is not allowed: the full-ring model's seeds have an integer "
                                     "number of loops in [1, 9]")
    with pytest.raises(ModelNotApplicable) as info:
        check_applicable(_ring(sides=5), "rod")
    rod = post_json(client, "/api/stable-states", {"design": {**DESIGN, "sides": 5}, "model": "rod"})
    assert rod.status_code == 422 and rod.json()["error"] == info.value.advice("search with model 'auto' or 'der'")
    unknown = post_json(client, "/api/stable-states", {"design": DESIGN, "nodes": 100})
    assert unknown.status_code == 422 and unknown.json()["error"] == "unknown field 'nodes'"
    assert client.post("/api/stable-states", content=json.dumps({"design": DESIGN}),
                       headers={"Content-Type": "text/plain"}).status_code == 415
    assert client.get("/api/stable-states/not-a-key").status_code == 404
    missing = client.get("/api/stable-states/" + "0" * 20)
    assert missing.status_code == 404 and "start it again with POST /api/stable-states" in missing.json()["error"]
    # a fold's key is no catalog's
    fold_key = fold_via_api(client, DESIGN)["key"]
    assert client.get(f"/api/stable-states/{fold_key}").status_code == 404


@pytest.mark.slow
def test_catalog_jobs_share_the_bounded_queue_and_cancel():
    """One slot, one waiting place: a waiting catalog leaves the line when cancelled, a fold
    job beyond the bound is 429, a running catalog's worker process is terminated."""
    hexagon = {**DESIGN, "curvature": -1.0}
    with client_for(max_running_jobs=1, max_waiting_jobs=1, warm=False) as client:
        first = post_json(client, "/api/stable-states", {"design": hexagon}).json()
        second = post_json(client, "/api/stable-states", {"design": CIRCLE}).json()
        assert first["kind"] == second["kind"] == "states"
        assert second["state"] == "queued" and second["position"] == 1 and second["progress"] == 0.0
        full = post_json(client, "/api/jobs", {"design": DESIGN, "model": "der"})
        assert full.status_code == 429 and full.json()["error"].startswith("the job queue is full (1 running, 1 "
                                                                             "waiting)")
        joined = post_json(client, "/api/stable-states", {"design": CIRCLE})
        assert joined.status_code == 202 and joined.json()["id"] == second["id"]  # the same design joins its job
        cancelled = client.delete(f"/api/jobs/{second['id']}").json()
        assert cancelled["state"] == "cancelled" and cancelled["key"] is None
        running, _ = wait_for(client, first["id"], ("running", "done", "failed"))
        assert running["state"] == "running" and running["progress"] is None
        job = client.app.state.jobs.get(first["id"])
        deadline = time.monotonic() + 60
        while (job._pool is None or not job._pool._processes) and time.monotonic() < deadline:
            time.sleep(0.05)
        pids = list(job._pool._processes)
        assert pids
        # past the worker's start (spawn and imports, about 2 s) into the catalog's own work
        # (about 9 s for this hexagon): the cancel stops a computation, not a process starting
        time.sleep(3.0)
        assert client.get(f"/api/jobs/{first['id']}").json()["state"] == "running"
        stopped = client.delete(f"/api/jobs/{first['id']}").json()
        assert stopped["state"] == "cancelled" and stopped["key"] is None and stopped["result"] is None
        for pid in pids:
            with pytest.raises(ProcessLookupError):
                os.kill(pid, 0)  # terminated and reaped
        key = _states_specs(hexagon).key
        assert first["key"] is None and client.get(f"/api/stable-states/{key}").status_code == 404
        assert client.app.state.cache.stats()["pinned"] == 0  # nothing stored of either catalog
        assert client.get("/api/status").json()["jobs"]["running"] == 0
        assert post_json(client, "/api/jobs", {"design": DESIGN, "model": "der"}).status_code == 202  # room again
