"""``ringfold serve``: the interactive ring designer in the browser, one more thin layer over the API.

Modules: :mod:`~ringfold.serve.app` (the FastAPI application, its endpoints, running it
with uvicorn), :mod:`~ringfold.serve.designs` (requests to specifications, through the
same builders and checks as the command line), :mod:`~ringfold.serve.live` (rod refolds
off the event loop, superseded requests dropped), :mod:`~ringfold.serve.cache` (the LRU
results cache), :mod:`~ringfold.serve.jobs` and :mod:`~ringfold.serve.worker` (full-ring
folds and stable-state catalogs in worker processes: a bounded queue, progress,
cancellation), :mod:`~ringfold.serve.payloads` (JSON and files of a stored fold, the
page's view of a catalog) and ``page/`` (the static page: HTML, JavaScript, CSS; plotly.js
comes from the installed ``plotly``).

Importing this package imports nothing of the web framework: job worker processes
import :mod:`ringfold.serve.worker` alone. ``create_app`` and ``ServeSettings`` are
loaded on first use.

>>> from ringfold.serve import create_app         # doctest: +SKIP
>>> app = create_app()                             # an ASGI application, e.g. for uvicorn
"""

from __future__ import annotations

__all__ = ["ServeSettings", "create_app"]


def __getattr__(name: str):
    if name in __all__:
        from . import app

        return getattr(app, name)
    raise AttributeError(f"module 'ringfold.serve' has no attribute {name!r}")
