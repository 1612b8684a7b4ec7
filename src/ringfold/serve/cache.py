"""The designer's results cache: computed folds and state catalogs by the key of their specifications (LRU).

Contract: :class:`ResultCache` maps :attr:`ringfold.serve.designs.FoldSpecs.key` (a hash
of every specification and of the numerics' revision, :func:`ringfold.io.spec_key`) to a
:class:`StoredFold`, keeps the ``capacity`` most recently used ones and is safe to use
from the event loop and the worker threads at once. A :class:`StoredFold` computes its
payloads (:mod:`ringfold.serve.payloads`) once, on first request, so returning to a
design costs nothing. Folds finished by jobs can be pinned (:meth:`ResultCache.pin`):
they outlive the eviction of live refolds, up to their own bound. State catalogs (jobs
too) are pinned as :class:`StoredStates`, under the key of
:class:`~ringfold.serve.designs.StatesSpecs` (never equal to a fold's), among the same
bounded pinned entries.

What this module does not do: fold, or persist anything (the cache lives in memory and
dies with the server).
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass, field

from ..results import FoldResult
from .designs import FoldSpecs, StatesSpecs

__all__ = ["ResultCache", "Stored", "StoredFold", "StoredStates"]


@dataclass
class StoredFold:
    """One computed fold and what the page asked of it (computed once).

    Attributes
    ----------
    key : str
        :attr:`FoldSpecs.key`.
    specs : FoldSpecs
    result : FoldResult
    notes : list of str
        Values the model changed (:func:`ringfold.serve.payloads.notes_of`).
    """

    key: str
    specs: FoldSpecs
    result: FoldResult
    notes: list[str] = field(default_factory=list)
    _curves: dict | None = field(default=None, repr=False)
    _analysis: dict | None = field(default=None, repr=False)
    _analysis_json: bytes | None = field(default=None, repr=False)
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    def curves(self) -> dict:
        """:func:`~ringfold.serve.payloads.curves_payload` with the key and notes (memoized)."""
        from .payloads import curves_payload

        with self._lock:
            if self._curves is None:
                self._curves = {"key": self.key, "notes": list(self.notes), **curves_payload(self.result)}
            return self._curves

    def analysis(self) -> dict:
        """:func:`~ringfold.serve.payloads.analysis_payload` with the key (memoized)."""
        from .payloads import analysis_payload

        with self._lock:
            if self._analysis is None:
                self._analysis = {"key": self.key, **analysis_payload(self.result, self.notes)}
            return self._analysis

    def analysis_json(self) -> bytes:
        """:meth:`analysis` as JSON bytes (memoized: the 3D view makes it a few hundred kB)."""
        import json

        payload = self.analysis()
        with self._lock:
            if self._analysis_json is None:
                self._analysis_json = json.dumps(payload, allow_nan=False, separators=(",", ":")).encode()
            return self._analysis_json


@dataclass
class StoredStates:
    """One computed state catalog as the page receives it.

    Attributes
    ----------
    key : str
        :attr:`StatesSpecs.key`.
    specs : StatesSpecs
    payload : dict
        :func:`ringfold.serve.payloads.states_payload` (JSON-ready).
    """

    key: str
    specs: StatesSpecs
    payload: dict
    _json: bytes | None = field(default=None, repr=False)
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    def payload_json(self) -> bytes:
        """The payload with the key and the models, as JSON bytes (memoized)."""
        import json

        with self._lock:
            if self._json is None:
                document = {"key": self.key, "models": [m.value for m in self.specs.models],
                            "max_loops": self.specs.max_loops, **self.payload}
                self._json = json.dumps(document, allow_nan=False, separators=(",", ":")).encode()
            return self._json


#: What the cache holds.
Stored = StoredFold | StoredStates


class ResultCache:
    """Least-recently-used map of spec keys to :class:`StoredFold` and :class:`StoredStates` (thread-safe).

    Parameters
    ----------
    capacity
        Live folds kept (a rod fold holds 2-5 MB of configurations).
    pinned_capacity
        Pinned folds kept (jobs' results), evicted oldest first beyond it.
    """

    def __init__(self, capacity: int = 64, pinned_capacity: int = 32):
        if capacity < 1 or pinned_capacity < 1:
            raise ValueError(f"cache capacities must be >= 1, got {capacity} and {pinned_capacity}")
        self.capacity = capacity
        self.pinned_capacity = pinned_capacity
        self._live: OrderedDict[str, Stored] = OrderedDict()
        self._pinned: OrderedDict[str, Stored] = OrderedDict()
        self._lock = threading.Lock()
        self.hits = 0
        self.misses = 0

    def get(self, key: str) -> Stored | None:
        """The fold or catalog stored under ``key`` (and mark it recently used), or ``None``."""
        with self._lock:
            for store in (self._pinned, self._live):
                if key in store:
                    store.move_to_end(key)
                    self.hits += 1
                    return store[key]
            self.misses += 1
            return None

    def put(self, stored: StoredFold) -> StoredFold:
        """Store ``stored`` (evicting the least recently used fold beyond the capacity)."""
        with self._lock:
            if stored.key in self._pinned:
                return self._pinned[stored.key]
            self._live[stored.key] = stored
            self._live.move_to_end(stored.key)
            while len(self._live) > self.capacity:
                self._live.popitem(last=False)
            return stored

    def pin(self, stored: Stored) -> Stored:
        """Store ``stored`` among the pinned entries (a job's result: a fold or a catalog)."""
        with self._lock:
            self._live.pop(stored.key, None)
            self._pinned[stored.key] = stored
            self._pinned.move_to_end(stored.key)
            while len(self._pinned) > self.pinned_capacity:
                self._pinned.popitem(last=False)
            return stored

    def __contains__(self, key: str) -> bool:
        with self._lock:
            return key in self._live or key in self._pinned

    def __len__(self) -> int:
        with self._lock:
            return len(self._live) + len(self._pinned)

    def stats(self) -> dict:
        """``{"live", "pinned", "capacity", "pinned_capacity", "hits", "misses"}``."""
        with self._lock:
            return {"live": len(self._live), "pinned": len(self._pinned), "capacity": self.capacity,
                    "pinned_capacity": self.pinned_capacity, "hits": self.hits, "misses": self.misses}
