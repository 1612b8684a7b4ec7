"""Latency and throughput of ``ringfold serve`` on loopback (a benchmark: it reports, never asserts).

Starts ``ringfold serve --port 0`` in a subprocess (the machine's default environment, as a
user would run it), waits until its kernels are warm, then measures

(a) the HTTP API, one client: ``POST /api/fold`` round trips for ``--changes`` distinct
    designs (the curvature of the hexagon stepped across its range, as a slider does),
    the server's fold time of each, the same designs again (answered from the cache), and
    the first ``GET /api/results/{key}/analysis`` (summary, folded shape, 3D view);
(b) the page in headless Chromium (skipped without ``/usr/bin/chromium`` or playwright):
    slider change to redrawn curves, as the page measures it itself (from the ``input``
    event, through the 20 ms debounce, the request and the fold, to the end of
    ``Plotly.react`` of both curves), for ``--changes`` isolated changes (each waits for
    the analysis, like a designer who pauses) and as many rapid ones (each right after
    the previous curves are drawn, like a drag);
(c) throughput: ``--clients`` concurrent clients (threads, one keep-alive connection and
    one page id each), each sending ``--per-client`` distinct designs one after the other.
    Nothing may be lost or mixed up: every answer must be 200, echo its own design and
    ``seq``, carry the spec key this process computes for that design, and a sample of
    answers must equal an in-process :func:`ringfold.fold` of the design.

Run from the repository root:

    PYTHONPATH=src python benchmarks/bench_serve.py               # about 1-2 minutes
    PYTHONPATH=src python benchmarks/bench_serve.py --no-browser --clients 5 --per-client 4
    PYTHONPATH=src python benchmarks/bench_serve.py --json out.json

Prints medians and 95th percentiles (nearest-rank) and always exits 0.
"""

from __future__ import annotations

import argparse
import http.client
import json
import math
import random
import re
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

CHROMIUM = Path("/usr/bin/chromium")
HEXAGON = {"family": "polygon", "sides": 6, "size": "source", "layers": 1, "R0": 200.0, "corner_radius": 5.0,
           "thickness": 0.5, "height": 2.0, "E": 200.0, "nu": 0.3}


def percentile(values, q: float) -> float:
    """Nearest-rank percentile ``q`` (0-100) of ``values``."""
    ordered = sorted(values)
    return ordered[max(0, math.ceil(q / 100 * len(ordered)) - 1)]


def describe(values) -> str:
    return (f"median {statistics.median(values):7.1f} ms, p95 {percentile(values, 95):7.1f} ms, "
            f"min {min(values):6.1f} ms, max {max(values):7.1f} ms (n = {len(values)})")


class Server:
    """``ringfold serve --port 0`` in a subprocess, its log in an anonymous file."""

    def __init__(self):
        self.log = tempfile.TemporaryFile(mode="w+")
        self.process = subprocess.Popen([sys.executable, "-m", "ringfold.cli", "serve", "--port", "0"],
                                        stdout=subprocess.PIPE, stderr=self.log, text=True)
        line = self.process.stdout.readline()
        match = re.search(r"http://(127\.0\.0\.1):(\d+)/", line)
        if match is None:
            self.stop()
            raise SystemExit(f"ringfold serve did not start: {line!r}")
        self.url = match.group(0)
        self.host, self.port = match.group(1), int(match.group(2))

    def connection(self) -> http.client.HTTPConnection:
        return http.client.HTTPConnection(self.host, self.port, timeout=120)

    def stop(self) -> None:
        if self.process.poll() is None:
            self.process.terminate()
        try:
            self.process.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self.process.kill()
        self.process.stdout.close()
        self.log.close()


def request(conn: http.client.HTTPConnection, method: str, path: str, payload=None) -> tuple[int, dict]:
    body = None if payload is None else json.dumps(payload)
    headers = {"Content-Type": "application/json"} if payload is not None else {}
    conn.request(method, path, body=body, headers=headers)
    response = conn.getresponse()
    return response.status, json.loads(response.read())


def wait_warm(server: Server) -> float:
    conn = server.connection()
    t0 = time.perf_counter()
    while True:
        _, status = request(conn, "GET", "/api/status")
        if status["warm"]:
            conn.close()
            return status["warm_seconds"]
        if time.perf_counter() - t0 > 180:
            raise SystemExit("the server's kernels did not warm up in 3 minutes")
        time.sleep(0.2)


def curvatures(n: int, offset: float) -> list[float]:
    """``n`` distinct curvatures inside the hexagon's range (3 decimals, like the slider)."""
    low, high = -2.0, 2.9
    return [round(low + (high - low) * (k + offset) / n, 3) for k in range(n)]


# --- (a) the API, one client ----------------------------------------------------------------------

def bench_api(server: Server, changes: int) -> dict:
    conn = server.connection()
    round_trips, fold_ms, cached, analysis = [], [], [], []
    designs = [{**HEXAGON, "curvature": c} for c in curvatures(changes, 0.1)]
    keys = []
    for seq, design in enumerate(designs):
        t0 = time.perf_counter()
        status, body = request(conn, "POST", "/api/fold", {"design": design, "client": "bench-api", "seq": seq})
        round_trips.append(1e3 * (time.perf_counter() - t0))
        assert status == 200, body
        fold_ms.append(1e3 * body["wall_seconds"])
        keys.append(body["key"])
        t0 = time.perf_counter()
        status, _ = request(conn, "GET", f"/api/results/{body['key']}/analysis")
        analysis.append(1e3 * (time.perf_counter() - t0))
    for seq, design in enumerate(designs, start=len(designs)):
        t0 = time.perf_counter()
        status, body = request(conn, "POST", "/api/fold", {"design": design, "client": "bench-api", "seq": seq})
        cached.append(1e3 * (time.perf_counter() - t0))
        assert status == 200 and body["cached"], body
    conn.close()
    return {"round_trip_ms": round_trips, "server_fold_ms": fold_ms, "cached_round_trip_ms": cached,
            "first_analysis_ms": analysis}


# --- (b) the page --------------------------------------------------------------------------------

def bench_browser(server: Server, changes: int) -> dict | None:
    if not CHROMIUM.exists():
        print("(b) skipped: /usr/bin/chromium is not installed")
        return None
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        print("(b) skipped: playwright is not installed")
        return None
    out = {}
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=[
            "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
            "--disable-component-update", "--disable-sync", "--no-first-run"])
        try:
            page = browser.new_page(viewport={"width": 1400, "height": 1000})
            page.goto(server.url)
            page.wait_for_function("() => window.ringfoldPage && ringfoldPage.analysis", timeout=120_000)
            for mode, offset in (("isolated", 0.35), ("rapid", 0.6)):
                latencies, parts = [], []
                for c in curvatures(changes, offset):
                    count = page.evaluate("() => ringfoldPage.timings.length")
                    page.locator("#curvature").fill(repr(c))
                    page.wait_for_function(
                        f"() => ringfoldPage.timings.length > {count} && ringfoldPage.design.curvature === {c!r}",
                        timeout=60_000)
                    if mode == "isolated":
                        page.wait_for_function("() => ringfoldPage.analysis && "
                                               "ringfoldPage.analysis.key === ringfoldPage.fold.key", timeout=60_000)
                    entry = page.evaluate("() => ringfoldPage.timings[ringfoldPage.timings.length - 1]")
                    latencies.append(entry["ms"])
                    parts.append(entry)
                out[f"{mode}_slider_to_curves_ms"] = latencies
                for part in ("wait_ms", "request_ms", "draw_ms"):
                    out[f"{mode}_{part}"] = [p[part] for p in parts]
            # returning to designs folded a moment ago: the cache answers
            returning = []
            for c in curvatures(changes, 0.6)[-20:]:
                count = page.evaluate("() => ringfoldPage.timings.length")
                page.locator("#curvature").fill(repr(c))
                page.wait_for_function(f"() => ringfoldPage.timings.length > {count}", timeout=60_000)
                entry = page.evaluate("() => ringfoldPage.timings[ringfoldPage.timings.length - 1]")
                if entry["cached"]:
                    returning.append(entry["ms"])
            out["cached_slider_to_curves_ms"] = returning
        finally:
            browser.close()
    return out


# --- (c) throughput ------------------------------------------------------------------------------

def bench_throughput(server: Server, clients: int, per_client: int, spot_checks: int) -> dict:
    from ringfold import fold
    from ringfold.serve.designs import Design, fold_specs

    grid = curvatures(clients * per_client, 0.85)
    random.Random(16).shuffle(grid)
    plans = [[{**HEXAGON, "curvature": grid[i * per_client + j]} for j in range(per_client)] for i in range(clients)]
    answers: list[list] = [[] for _ in range(clients)]
    latencies: list[float] = []
    lock = threading.Lock()
    start = threading.Barrier(clients + 1)

    def client(i: int) -> None:
        conn = server.connection()
        start.wait()
        for seq, design in enumerate(plans[i]):
            t0 = time.perf_counter()
            try:
                status, body = request(conn, "POST", "/api/fold", {"design": design, "client": f"bench-{i}",
                                                                    "seq": seq})
            except (OSError, http.client.HTTPException) as exc:
                status, body = -1, {"error": repr(exc)}
            with lock:
                latencies.append(1e3 * (time.perf_counter() - t0))
            answers[i].append((seq, design, status, body))
        conn.close()

    threads = [threading.Thread(target=client, args=(i,)) for i in range(clients)]
    for t in threads:
        t.start()
    start.wait()
    t0 = time.perf_counter()
    for t in threads:
        t.join()
    wall = time.perf_counter() - t0

    problems = []
    for i, plan in enumerate(plans):
        if len(answers[i]) != len(plan):
            problems.append(f"client {i}: {len(answers[i])} answers for {len(plan)} requests")
        for seq, design, status, body in answers[i]:
            if status != 200:
                problems.append(f"client {i} seq {seq}: HTTP {status} {body.get('error')}")
                continue
            key = fold_specs(Design(**design)).key
            if body["seq"] != seq or body["design"]["curvature"] != design["curvature"] or body["key"] != key:
                problems.append(f"client {i} seq {seq}: answer of another request ({body['design']['curvature']})")
            if f"c = {design['curvature']:g}," not in body["description"]:
                problems.append(f"client {i} seq {seq}: description {body['description']!r}")
    sample = random.Random(20).sample([a for row in answers for a in row if a[2] == 200],
                                      min(spot_checks, clients * per_client))
    for _, design, _, body in sample:
        specs = fold_specs(Design(**design))
        expected = fold(specs.ring, specs.section, specs.material)
        if body["curves"]["moment_bar"] != expected.path.moment_bar.tolist():
            problems.append(f"curvature {design['curvature']}: curves differ from an in-process fold")
    return {"clients": clients, "requests": clients * per_client, "wall_seconds": wall,
            "folds_per_second": clients * per_client / wall, "latency_under_load_ms": latencies,
            "problems": problems, "spot_checked": len(sample)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--changes", type=int, default=50, help="slider changes / designs per latency series")
    parser.add_argument("--clients", type=int, default=20, help="concurrent clients of the throughput run")
    parser.add_argument("--per-client", type=int, default=10, help="designs each client folds")
    parser.add_argument("--spot-checks", type=int, default=10, help="answers compared with an in-process fold")
    parser.add_argument("--no-browser", action="store_true", help="skip the page's own measurement (b)")
    parser.add_argument("--json", type=Path, default=None, help="also write every number to this file")
    args = parser.parse_args()

    server = Server()
    results = {}
    try:
        warm = wait_warm(server)
        print(f"ringfold serve at {server.url}: kernels warm {warm:.2f} s after start")
        api = bench_api(server, args.changes)
        results["api"] = api
        print("(a) HTTP API, one client, distinct designs (rod model, hexagon, c across its range):")
        print(f"    POST /api/fold round trip     {describe(api['round_trip_ms'])}")
        print(f"    ... of which the fold         {describe(api['server_fold_ms'])}")
        print(f"    the same designs again (cache) {describe(api['cached_round_trip_ms'])}")
        print(f"    first analysis of a fold      {describe(api['first_analysis_ms'])}")
        if not args.no_browser:
            page = bench_browser(server, args.changes)
            if page:
                results["browser"] = page
                print("(b) the page in headless Chromium, slider change to redrawn curves (20 ms debounce included):")
                for mode in ("isolated", "rapid"):
                    print(f"    {mode + ' changes':29s} {describe(page[mode + '_slider_to_curves_ms'])}")
                    print(f"      debounce + request start    {describe(page[mode + '_wait_ms'])}")
                    print(f"      request to answer           {describe(page[mode + '_request_ms'])}")
                    print(f"      drawing both curves         {describe(page[mode + '_draw_ms'])}")
                if page["cached_slider_to_curves_ms"]:
                    print(f"    returning to a design         {describe(page['cached_slider_to_curves_ms'])}")
        load = bench_throughput(server, args.clients, args.per_client, args.spot_checks)
        results["throughput"] = load
        print(f"(c) {load['clients']} concurrent clients, {load['requests']} distinct folds: "
              f"{load['wall_seconds']:.2f} s, {load['folds_per_second']:.1f} folds/s")
        print(f"    latency under load            {describe(load['latency_under_load_ms'])}")
        if load["problems"]:
            print(f"    {len(load['problems'])} PROBLEMS (lost or mixed-up answers):")
            for problem in load["problems"][:20]:
                print(f"      {problem}")
        else:
            print(f"    nothing lost or mixed up: every answer echoes its request and its spec key; "
                  f"{load['spot_checked']} answers equal an in-process fold")
    finally:
        server.stop()
    if args.json is not None:
        args.json.write_text(json.dumps(results, indent=1) + "\n")


if __name__ == "__main__":
    main()
