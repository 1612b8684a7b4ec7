"""The designer's web application (FastAPI): the page, its API, and how to serve it.

Contract: :func:`create_app` builds the ASGI application, a thin layer over the Python
API through :mod:`ringfold.serve.designs` (requests to specifications),
:mod:`ringfold.serve.live` (rod refolds on a thread pool, superseded requests dropped,
an LRU results cache), :mod:`ringfold.serve.jobs` (full-ring folds and stable-state
catalogs in worker processes, a bounded queue) and :mod:`ringfold.serve.payloads` (JSON
and files of a stored fold, the page's view of a catalog).
:func:`bind` and :func:`serve` run it with uvicorn on a socket bound beforehand (so the
address, port 0 included, is known before the server starts).

Endpoints (JSON unless stated; every error is ``{"error": message}``, sometimes with a
``hint``, and the message is the API's):

========  ==================================  ================================================
GET       ``/``                               the page (``page/``), ``/static/*`` its files,
                                              ``/vendor/plotly.min.js`` plotly.js from the
                                              installed ``plotly`` package (no CDN)
GET       ``/api/status``                     kernels warm?, version, queue, cache, features
GET       ``/api/range?sides=&size=``         admissible curvature range, slider ends
POST      ``/api/fold``                       live rod refold of a design (``FoldRequest``):
                                              curves and snapping point; 409 when superseded
GET       ``/api/results/{key}``              the same payload for a stored fold
GET       ``/api/results/{key}/analysis``     summary (with ``null_reasons``), folded shape,
                                              3D view; ``?client=&seq=`` supersede like a fold
GET       ``/api/results/{key}/files/{name}`` downloads: ``summary.json``, ``curves.csv``,
                                              ``fold.nc``, ``{moment,energy,shapes,
                                              snapshots,report}.png`` (made in memory)
POST      ``/api/ring-file``                  an uploaded ring file (JSON bytes, at most
                                              ``MAX_INPUT_BYTES``): its ring, or 413/422
POST      ``/api/jobs``                       start a fold job (``JobRequest``); 429 when full
GET       ``/api/jobs/{id}``                  state, progress, place in line, ``result`` path
DELETE    ``/api/jobs/{id}``                  cancel (a fold or a catalog)
POST      ``/api/stable-states``              start the stable-state catalog of a design as a
                                              job (``StatesRequest``: ``design``, ``model``
                                              auto/rod/der, ``max_loops``): 202 and the job,
                                              the same queue (429 when full), ``kind``
                                              ``"states"``, ``progress`` ``null`` while it runs;
                                              422 for a design a fold refuses (same message);
                                              501 without ``ringfold.states``
GET       ``/api/stable-states/{key}``        a finished catalog: ``StateCatalog.to_dict()``
                                              with ``key``, ``models``, ``max_loops`` and each
                                              state's ``outline`` (``[[u, v], ...]`` in ``R0``,
                                              at most 400 points); 404 once evicted
GET       ``/api/stable-states``              405 (``Allow: POST``): a catalog takes seconds,
                                              so it is started with POST and fetched by key
========  ==================================  ================================================

A job's result is where its ``result`` field says once ``state`` is ``done``
(``/api/results/{key}`` for a fold, ``/api/stable-states/{key}`` for a catalog); a catalog
is cached under its design's key like a fold, so asking again is a finished job at once.

Safe by default: bodies are read with a size limit before parsing and must be
``application/json`` (so a foreign web page cannot post to the server without a CORS
preflight, which it refuses); the ``Host`` header must name the loopback address unless
remote access was allowed (DNS rebinding); the page's Content-Security-Policy lets it
connect to its own origin only; no path from a client touches the disk (downloads are
generated in memory); a ``ValueError`` of a specification is HTTP 422 with its message.
Logging goes to the ``ringfold.serve`` loggers, never to stdout.
"""

from __future__ import annotations

import asyncio
import contextlib
import importlib.util
import logging
import socket
from dataclasses import dataclass
from importlib import resources

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, JSONResponse, Response
from fastapi.staticfiles import StaticFiles
from starlette.middleware.trustedhost import TrustedHostMiddleware

from .._version import __version__
from ..limits import MAX_INPUT_BYTES
from ..results import Model
from .cache import ResultCache, StoredFold, StoredStates
from .designs import (LIVE_MAX_SECONDS, DesignError, FoldRequest, JobRequest, StatesRequest, contact_available,
                      fold_specs, job_options, parse_model, parse_ring_file, slider_range, states_specs)
from .jobs import JobQueue, QueueFull
from .live import LiveFolder, Superseded
from .payloads import DOWNLOADS, download

__all__ = ["LOOPBACK_HOSTS", "ServeSettings", "address_of", "bind", "create_app", "host_header", "is_loopback",
           "serve"]

log = logging.getLogger(__name__)

#: ``Host`` headers of this machine's loopback addresses (IPv6 in brackets, as in URLs).
LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "[::1]")

#: Largest body of a fold or job request: a design with an embedded ring file (whose own
#: text is limited to MAX_INPUT_BYTES) re-serialized by the page.
MAX_REQUEST_BYTES = 2 * MAX_INPUT_BYTES

#: The page's Content-Security-Policy: scripts, styles and connections of its own origin
#: only (plotly.js draws with inline styles and WebGL, figures are data: and blob: URLs).
CONTENT_SECURITY_POLICY = ("default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; "
                           "img-src 'self' data: blob:; connect-src 'self'; worker-src 'self' blob:; "
                           "object-src 'none'; base-uri 'none'; frame-ancestors 'none'; form-action 'none'")

_KEY_PATTERN = r"^[0-9a-f]{20}$"


@dataclass(frozen=True)
class ServeSettings:
    """How the server runs.

    Attributes
    ----------
    live_workers : int
        Threads refolding at once (see :class:`~ringfold.serve.live.LiveFolder`).
    max_running_jobs, max_waiting_jobs : int
        The job queue's bounds, folds and catalogs together (beyond: HTTP 429).
    cache_size, pinned_size : int
        Live folds and job results (folds and catalogs) kept in memory.
    live_max_seconds : float
        Refuse live refolds estimated to take longer (the page offers a job).
    warm : bool
        Load the numerical kernels in a thread at start.
    allowed_hosts : tuple of str
        Accepted ``Host`` headers (``("*",)`` for any: remote access).
    """

    live_workers: int = 1
    max_running_jobs: int = 2
    max_waiting_jobs: int = 8
    cache_size: int = 64
    pinned_size: int = 32
    live_max_seconds: float = LIVE_MAX_SECONDS
    warm: bool = True
    allowed_hosts: tuple[str, ...] = LOOPBACK_HOSTS


class ApiError(Exception):
    """An HTTP error with a message for the page (``headers``: extra response headers, e.g. ``Allow``)."""

    def __init__(self, status: int, message: str, headers: dict[str, str] | None = None, **extra):
        super().__init__(message)
        self.status, self.message, self.extra, self.headers = status, message, extra, headers


def _page_files():
    """The page's folder inside the installed package."""
    return resources.files("ringfold.serve") / "page"


def states_available() -> bool:
    """Whether the stable-state catalog (``ringfold.states``) is installed."""
    return importlib.util.find_spec("ringfold.states") is not None


async def read_body(request: Request, limit: int, what: str) -> bytes:
    """The request's body, read in pieces and refused (413) beyond ``limit`` bytes.

    Also refuses bodies that are not declared ``application/json`` (415): a foreign web
    page can only send those after a CORS preflight, which this server never grants.
    """
    kind = request.headers.get("content-type", "").split(";")[0].strip().lower()
    if kind != "application/json":
        raise ApiError(415, f"{what} must be sent as application/json, got {kind or 'no content type'}")
    declared = request.headers.get("content-length")
    if declared is not None and declared.isdigit() and int(declared) > limit:
        raise ApiError(413, f"{what} has {int(declared)} bytes; at most {limit} are read")
    chunks, size = [], 0
    async for chunk in request.stream():
        size += len(chunk)
        if size > limit:
            raise ApiError(413, f"{what} has more than {limit} bytes; at most {limit} are read")
        chunks.append(chunk)
    return b"".join(chunks)


def _text(body: bytes, what: str) -> str:
    """``body`` decoded as UTF-8, or a 422 naming ``what``."""
    try:
        return body.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ApiError(422, f"{what} is not UTF-8 text (byte {exc.start})") from None


def create_app(settings: ServeSettings | None = None) -> FastAPI:
    """The designer's ASGI application (see the module docstring for its endpoints).

    Parameters
    ----------
    settings
        :class:`ServeSettings` (default: loopback only, 1 folding thread, 2 running and 8
        waiting jobs, 64 cached folds).
    """
    settings = settings or ServeSettings()
    cache = ResultCache(settings.cache_size, settings.pinned_size)
    live = LiveFolder(cache, settings.live_workers)
    jobs = JobQueue(cache, settings.max_running_jobs, settings.max_waiting_jobs)

    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI):
        if settings.warm:
            live.start_warming()
        else:
            live.warm.set()
        try:
            yield
        finally:
            await jobs.shutdown()
            live.shutdown()

    app = FastAPI(title="ringfold designer", version=__version__, lifespan=lifespan,
                  docs_url=None, redoc_url=None, openapi_url="/api/openapi.json")
    app.state.settings, app.state.cache, app.state.live, app.state.jobs = settings, cache, live, jobs
    if "*" not in settings.allowed_hosts:
        app.add_middleware(TrustedHostMiddleware, allowed_hosts=list(settings.allowed_hosts))

    @app.middleware("http")
    async def security_headers(request: Request, call_next):
        response = await call_next(request)
        response.headers.setdefault("Content-Security-Policy", CONTENT_SECURITY_POLICY)
        response.headers.setdefault("X-Content-Type-Options", "nosniff")
        response.headers.setdefault("Referrer-Policy", "no-referrer")
        response.headers.setdefault("Cache-Control", "no-store")
        return response

    @app.exception_handler(ApiError)
    async def api_error(request: Request, exc: ApiError):
        return JSONResponse({"error": exc.message, **exc.extra}, status_code=exc.status, headers=exc.headers)

    @app.exception_handler(DesignError)
    async def design_error(request: Request, exc: DesignError):
        extra = {"hint": exc.hint} if exc.hint else {}
        return JSONResponse({"error": str(exc), **extra}, status_code=422)

    @app.exception_handler(RequestValidationError)
    async def query_error(request: Request, exc: RequestValidationError):
        errors = exc.errors()
        first = errors[0] if errors else {}
        where = ".".join(str(p) for p in first.get("loc", ()) if p not in ("query", "path", "body"))
        return JSONResponse({"error": f"{where}: {first.get('msg', 'is not allowed')}"}, status_code=422)

    @app.exception_handler(Superseded)
    async def superseded(request: Request, exc: Superseded):
        return JSONResponse({"error": str(exc), "superseded": True, "latest": exc.latest}, status_code=409)

    # --- the page ---------------------------------------------------------------------

    page = _page_files()

    @app.get("/", include_in_schema=False)
    async def index():
        """The page."""
        with resources.as_file(page / "index.html") as path:
            return FileResponse(path, media_type="text/html; charset=utf-8")

    plotly_js: list[bytes] = []

    @app.get("/vendor/plotly.min.js", include_in_schema=False)
    async def plotly_script():
        """plotly.js of the installed ``plotly`` package (read once)."""
        if not plotly_js:
            from plotly.offline import get_plotlyjs

            plotly_js.append(get_plotlyjs().encode())
        return Response(plotly_js[0], media_type="text/javascript; charset=utf-8",
                        headers={"Cache-Control": "max-age=86400"})

    with resources.as_file(page) as page_dir:
        app.mount("/static", StaticFiles(directory=page_dir), name="static")

    # --- status -----------------------------------------------------------------------

    @app.get("/api/status")
    async def status():
        """Whether the kernels are warm, the version, the queue, the cache and the optional features."""
        return {"version": __version__, "warm": live.warm.is_set(), "warm_seconds": live.warm_seconds,
                "warm_error": live.warm_error, "jobs": jobs.stats(), "cache": cache.stats(),
                "folded": live.folded, "superseded": live.superseded,
                # "stable_states": the page's panel runs catalogs (POST /api/stable-states);
                # "states_catalog": whether ringfold.states is installed (the panel needs it)
                "features": {"stable_states": states_available(), "states_catalog": states_available(),
                             "contact": contact_available()},
                "limits": {"max_input_bytes": MAX_INPUT_BYTES, "live_max_seconds": settings.live_max_seconds}}

    @app.get("/api/range")
    async def curvature_range(sides: int = 6, size: str = "source"):
        """The admissible curvature range of a ``sides``-gon and the slider's ends inside it."""
        if size not in ("source", "length", "circumradius"):
            raise ApiError(422, f"size {size!r} is not allowed; allowed: source, length, circumradius")
        return slider_range(sides, size)

    # --- folds ------------------------------------------------------------------------

    def stored_or_404(key: str) -> StoredFold:
        """The stored fold under ``key``, or a 404 that says to fold again."""
        stored = cache.get(key)
        if isinstance(stored, StoredStates):
            raise ApiError(404, f"{key!r} is a stable-state catalog, not a fold: GET /api/stable-states/{key}")
        if stored is None:
            raise ApiError(404, f"no fold is stored under {key!r} (evicted from the cache, or never folded): "
                                "fold the design again")
        return stored

    @app.post("/api/fold")
    async def fold_live(request: Request):
        """Refold a design live with the rod model: its curves and snapping point (a ``FoldRequest``)."""
        body = _text(await read_body(request, MAX_REQUEST_BYTES, "a fold request"), "a fold request")
        fold_request = parse_model(FoldRequest, body, "the fold request")
        # off the event loop: checking a ring file of 1000 pieces against its schema takes ~40 ms
        specs = await asyncio.to_thread(fold_specs, fold_request.design, Model.ROD,
                                        max_seconds=settings.live_max_seconds, too_slow_hint="run it as a job")
        stored, cached = await live.fold(specs, fold_request.client, fold_request.seq)
        return JSONResponse({**stored.curves(), "cached": cached, "seq": fold_request.seq,
                             "design": fold_request.design.model_dump(exclude={"ring_file"})})

    @app.get("/api/results/{key}")
    async def result_curves(key: str):
        """The curves of a stored fold (a job's, or a live one's)."""
        _check_key(key)
        return JSONResponse({**stored_or_404(key).curves(), "cached": True})

    @app.get("/api/results/{key}/analysis")
    async def result_analysis(key: str, client: str | None = None, seq: int = 0):
        """Summary (with ``null_reasons``), folded shape and 3D view of a stored fold."""
        _check_key(key)
        stored = stored_or_404(key)
        return Response(await live.analysis(stored, client, seq), media_type="application/json")

    @app.get("/api/results/{key}/files/{name}")
    async def result_file(key: str, name: str):
        """A file of a stored fold, generated in memory (see :data:`~ringfold.serve.payloads.DOWNLOADS`)."""
        _check_key(key)
        if name not in DOWNLOADS:
            raise ApiError(404, f"no file {name!r}; available: {', '.join(DOWNLOADS)}")
        stored = stored_or_404(key)
        stem = f"ringfold-{stored.result.model.value}-{key[:8]}"
        try:
            made = await live.in_files_thread(lambda: download(stored.result, name, stem=stem, notes=stored.notes))
        except ValueError as exc:
            raise ApiError(422, str(exc)) from None
        return Response(made.content, media_type=made.media_type,
                        headers={"Content-Disposition": f'attachment; filename="{made.filename}"'})

    @app.post("/api/ring-file")
    async def ring_file(request: Request):
        """Check an uploaded ring file (its JSON bytes) and describe its ring."""
        body = await read_body(request, MAX_INPUT_BYTES, "the ring file")
        mapping, ring = await asyncio.to_thread(parse_ring_file, body)
        from ..fold import applicable_models

        return {"ring_file": mapping, "description": ring.description, "pieces": len(ring.segments),
                "symmetric": ring.has_double_mirror_symmetry,
                "models": [m.value for m in applicable_models(ring)]}

    # --- jobs -------------------------------------------------------------------------

    @app.post("/api/jobs", status_code=202)
    async def submit_job(request: Request):
        """Start a fold as a job (a ``JobRequest``); 429 when the queue is full."""
        body = _text(await read_body(request, MAX_REQUEST_BYTES, "a job request"), "a job request")
        job_request = parse_model(JobRequest, body, "the job request")
        specs = await asyncio.to_thread(fold_specs, job_request.design, Model(job_request.model),
                                        job_options(job_request))
        try:
            job = jobs.submit(specs, job_request.nodes)
        except QueueFull as exc:
            raise ApiError(429, str(exc)) from None
        return jobs.describe(job)

    def job_or_404(job_id: str):
        """The job ``job_id``, or a 404."""
        job = jobs.get(job_id)
        if job is None:
            raise ApiError(404, f"no job {job_id[:40]!r} (finished long ago, or never started)")
        return job

    @app.get("/api/jobs/{job_id}")
    async def job_status(job_id: str):
        """A job's state, progress and place in the line."""
        return jobs.describe(job_or_404(job_id))

    @app.delete("/api/jobs/{job_id}")
    async def cancel_job(job_id: str):
        """Cancel a job (a running one's worker process is terminated)."""
        job = await jobs.cancel(job_or_404(job_id))
        return jobs.describe(job)

    # --- stable states ----------------------------------------------------------------

    def states_or_501() -> None:
        if not states_available():
            raise ApiError(501, "the stable-state catalog (ringfold.states) is not part of this installation")

    @app.post("/api/stable-states", status_code=202)
    async def submit_states(request: Request):
        """Start the stable-state catalog of a design as a job (a ``StatesRequest``); 429 when the queue is full."""
        states_or_501()
        body = _text(await read_body(request, MAX_REQUEST_BYTES, "a stable-states request"), "a stable-states request")
        states_request = parse_model(StatesRequest, body, "the stable-states request")
        specs = await asyncio.to_thread(states_specs, states_request)
        try:
            job = jobs.submit(specs)
        except QueueFull as exc:
            raise ApiError(429, str(exc)) from None
        return jobs.describe(job)

    @app.get("/api/stable-states")
    async def stable_states_how():
        """405: a catalog is started with POST (it takes seconds) and fetched by its key."""
        states_or_501()
        raise ApiError(405, "a stable-state catalog takes seconds: start it with POST /api/stable-states (a JSON "
                            "body {\"design\": ...}), follow the job at /api/jobs/{id}, then GET the path in its "
                            "'result' field (/api/stable-states/{key})", headers={"Allow": "POST"})

    @app.get("/api/stable-states/{key}")
    async def stable_states_result(key: str):
        """A finished catalog: its ``to_dict()`` with every state's outline."""
        _check_key(key)
        stored = cache.get(key)
        if not isinstance(stored, StoredStates):
            raise ApiError(404, f"no stable-state catalog is stored under {key!r} (evicted from the cache, never "
                                "computed, or a fold's key): start it again with POST /api/stable-states")
        return Response(await asyncio.to_thread(stored.payload_json), media_type="application/json")

    return app


def _check_key(key: str) -> None:
    """404 unless ``key`` looks like a spec key (20 hexadecimal digits)."""
    import re

    if not re.fullmatch(_KEY_PATTERN, key):
        raise ApiError(404, "a result key is 20 hexadecimal digits")


def is_loopback(host: str) -> bool:
    """Whether ``host`` (a name or an address) reaches this machine only."""
    import ipaddress

    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def host_header(host: str) -> str:
    """``host`` as it appears in a ``Host`` header (IPv6 addresses in brackets)."""
    host = host.strip("[]")
    return f"[{host}]" if ":" in host else host.lower()


def bind(host: str, port: int) -> socket.socket:
    """A listening TCP socket on ``host:port`` (port 0: a free port; read it from the socket).

    Raises
    ------
    OSError
        When the address cannot be bound (in use, not an address of this machine).
    """
    family, kind, proto, _, address = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)[0]
    sock = socket.socket(family, kind, proto)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind(address)
        sock.listen(128)
    except OSError:
        sock.close()
        raise
    sock.set_inheritable(True)
    return sock


def address_of(sock: socket.socket) -> str:
    """``http://host:port/`` of a bound socket (IPv6 hosts in brackets)."""
    host, port = sock.getsockname()[:2]
    return f"http://[{host}]:{port}/" if ":" in host else f"http://{host}:{port}/"


def serve(app: FastAPI, sock: socket.socket, *, log_level: str = "warning") -> None:
    """Run ``app`` with uvicorn on ``sock`` until interrupted (Ctrl-C or SIGTERM)."""
    import uvicorn

    config = uvicorn.Config(app, log_level=log_level, access_log=False, lifespan="on", ws="none",
                            timeout_graceful_shutdown=5, limit_concurrency=256)
    uvicorn.Server(config).run(sockets=[sock])
