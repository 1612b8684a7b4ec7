"""Ring files: a general ring as a JSON chain of arcs and lines, parsed against a schema.

Contract: :func:`ring_from_dict` turns a parsed ring file into an
:class:`~ringfold.geometry.ArcChainRing` after checking it against :data:`RING_SCHEMA`
(JSON Schema, draft 2020-12: types, ranges, required and unknown keys), and
:func:`read_ring_file` reads one from disk with bounded size and nesting. Every problem
is a :class:`RingFileError` (a :class:`ValueError`) that names the field by its path
(``pieces[2].arc.radius``), the value (shortened) and what is allowed; nothing of the
input is evaluated. Geometric checks (the chain closes, its turning is a whole number of
turns, a declared symmetry holds, distinct loading points) are the ring's own
(:class:`~ringfold.geometry.ArcChainRing`).

Format (lengths in millimetres, angles in degrees, positive arcs turn left; the chain
starts at the first loading point), for example a stadium loaded at the middles of its arcs::

    {"name": "stadium", "R0": 200,
     "pieces": [{"arc": {"radius": 100, "angle": 90}}, {"line": {"length": 150}},
                {"arc": {"radius": 100, "angle": 180}}, {"line": {"length": 150}},
                {"arc": {"radius": 100, "angle": 90}}],
     "loading": [{"at": 0.0, "sense": -1}, {"at": 0.5, "sense": -1}],
     "symmetric": true}

A piece may give its natural curvatures ``"natural": [k1_0, k2_0, k3_0]`` (1/mm: in-plane,
out-of-plane, twist) when they differ from the assembled ones (``1/radius`` signed, 0 for a
line): the ring is then prestressed or rests in 3D (:mod:`ringfold.rest_shape`).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from pathlib import Path

from .geometry import ArcChainRing, LoadingPoint, Segment, SegmentKind
from .limits import MAX_CHAIN_PIECES, parse_json, read_input_text, short_repr
from .units import MM

__all__ = ["RING_SCHEMA", "RingFileError", "read_ring_file", "ring_from_dict"]

#: Largest number of loading points.
MAX_LOADING_POINTS = 16

_NUMBER = {"type": "number"}

#: A piece's natural curvatures ``[k1_0, k2_0, k3_0]`` in 1/mm.
_NATURAL = {"type": "array", "minItems": 3, "maxItems": 3, "items": _NUMBER,
            "description": "natural curvatures [k1_0, k2_0, k3_0] in 1/mm: in-plane, out-of-plane, twist"}

RING_SCHEMA: dict = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "ringfold ring file",
    "type": "object",
    "additionalProperties": False,
    "required": ["pieces"],
    "properties": {
        "name": {"type": "string", "minLength": 1, "maxLength": 100},
        "R0": {**_NUMBER, "exclusiveMinimum": 0, "description": "normalization length in mm"},
        "pieces": {
            "type": "array", "minItems": 1, "maxItems": MAX_CHAIN_PIECES,
            "items": {
                "type": "object", "minProperties": 1, "maxProperties": 1,
                "additionalProperties": False,
                "properties": {
                    "arc": {"type": "object", "additionalProperties": False, "required": ["radius", "angle"],
                            "properties": {"radius": {**_NUMBER, "exclusiveMinimum": 0},
                                           "angle": {**_NUMBER, "minimum": -360, "maximum": 360,
                                                     "not": {"const": 0}},
                                           "natural": _NATURAL}},
                    "line": {"type": "object", "additionalProperties": False, "required": ["length"],
                             "properties": {"length": {**_NUMBER, "exclusiveMinimum": 0}, "natural": _NATURAL}},
                },
            },
        },
        "loading": {
            "type": "array", "minItems": 2, "maxItems": MAX_LOADING_POINTS,
            "items": {"type": "object", "additionalProperties": False, "required": ["at", "sense"],
                      "properties": {"at": {**_NUMBER, "minimum": 0, "exclusiveMaximum": 1},
                                     "sense": {"type": "integer", "enum": [-1, 1]}}},
        },
        "symmetric": {"type": "boolean"},
    },
}



@functools.cache
def _validator():
    """The schema's validator, built on first use (jsonschema is not imported before a ring file is read)."""
    import jsonschema

    return jsonschema.Draft202012Validator(RING_SCHEMA)

#: What each schema keyword demands, in words, for the messages.
_DEMANDS = {
    "type": lambda s: f"must be of type {s['type']}",
    "exclusiveMinimum": lambda s: f"must be greater than {s['exclusiveMinimum']:g}",
    "minimum": lambda s: f"must be at least {s['minimum']:g}",
    "maximum": lambda s: f"must be at most {s['maximum']:g}",
    "exclusiveMaximum": lambda s: f"must be less than {s['exclusiveMaximum']:g}",
    "enum": lambda s: f"must be one of {', '.join(map(str, s['enum']))}",
    "minItems": lambda s: f"needs at least {s['minItems']} entries",
    "maxItems": lambda s: f"may have at most {s['maxItems']} entries",
    "minLength": lambda s: "must not be empty",
    "maxLength": lambda s: f"may have at most {s['maxLength']} characters",
    "not": lambda s: "must not be zero",
    "minProperties": lambda s: "must be one piece: {\"arc\": {\"radius\": R, \"angle\": A}} or {\"line\": {\"length\": L}}",
    "maxProperties": lambda s: "must be one piece: {\"arc\": {\"radius\": R, \"angle\": A}} or {\"line\": {\"length\": L}}",
}


class RingFileError(ValueError):
    """A ring file that cannot be used (the message names the field and what is allowed)."""


def _field(path) -> str:
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(top level)"


def _message(error) -> str:
    """The words for one ``jsonschema.ValidationError``."""
    where = _field(error.absolute_path)
    if error.validator == "required":
        missing = [k for k in error.validator_value if not isinstance(error.instance, Mapping) or k not in error.instance]
        return f"{where}: missing {', '.join(repr(k) for k in missing)}"
    if error.validator == "additionalProperties":
        allowed = sorted(error.schema.get("properties", {}))
        unknown = sorted(set(error.instance) - set(allowed)) if isinstance(error.instance, Mapping) else []
        return (f"{where}: unknown {'keys' if len(unknown) > 1 else 'key'} "
                f"{', '.join(short_repr(k, 30) for k in unknown[:5])}; allowed: {', '.join(allowed)}")
    demand = _DEMANDS.get(error.validator)
    text = demand(error.schema) if demand else f"fails the schema's {error.validator!r} rule"
    return f"{where} = {short_repr(error.instance)} {text}"


def _validate(data) -> None:
    import jsonschema.exceptions

    errors = sorted(_validator().iter_errors(data), key=lambda e: (len(e.absolute_path), list(map(str, e.absolute_path))))
    if errors:
        first = jsonschema.exceptions.best_match(errors) or errors[0]
        more = f" (and {len(errors) - 1} more problem{'s' if len(errors) > 2 else ''})" if len(errors) > 1 else ""
        raise RingFileError(_message(first) + more)


def ring_from_dict(data, *, source: str = "ring file") -> ArcChainRing:
    """The ring of a parsed ring file (see the module docstring for the format).

    Raises
    ------
    RingFileError
        When the mapping does not follow the schema, or the chain is not a valid ring
        (the geometric checks of :class:`~ringfold.geometry.ArcChainRing`).
    """
    try:
        _validate(data)
    except RingFileError as exc:
        raise RingFileError(f"{source}: {exc}") from None
    pieces = []
    for k, item in enumerate(data["pieces"]):
        kind, body = next(iter(item.items()))
        natural = tuple(float(v) / MM for v in body["natural"]) if "natural" in body else None
        try:
            if kind == "arc":
                radius, angle = float(body["radius"]) * MM, math.radians(float(body["angle"]))
                pieces.append(Segment(radius * abs(angle), math.copysign(1.0 / radius, angle), SegmentKind.ARC,
                                      natural))
            else:
                pieces.append(Segment(float(body["length"]) * MM, 0.0, SegmentKind.SIDE, natural))
        except ValueError as exc:
            raise RingFileError(f"{source}: pieces[{k}].{kind}.natural: {exc}") from None
    total = sum(p.length for p in pieces)
    loading = None
    if "loading" in data:
        loading = tuple(LoadingPoint(float(p["at"]) * total, int(p["sense"])) for p in data["loading"])
    try:
        return ArcChainRing(tuple(pieces), float(data.get("R0", 200.0)) * MM, loading, bool(data.get("symmetric", False)),
                            str(data.get("name", "arc chain")))
    except ValueError as exc:
        raise RingFileError(f"{source}: {exc}") from None


def read_ring_file(path: str | Path) -> ArcChainRing:
    """Read, check and build a ring file (JSON, at most :data:`ringfold.limits.MAX_INPUT_BYTES`)."""
    try:
        data = parse_json(read_input_text(path, "ring file"), str(path))
    except ValueError as exc:
        raise RingFileError(str(exc)) from None
    return ring_from_dict(data, source=str(path))
