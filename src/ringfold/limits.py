"""The ranges of values the package accepts, defined once (physics-free).

Contract: constants and checks that raise :class:`ValueError` naming the value and the
allowed range. The ranges are not the physics' limits (those are in
:func:`ringfold.specs.check_validity`: a slender rod, corners wider than the strip) but
what the arithmetic and the machine support: lengths far from floating-point overflow,
problem sizes that end in reasonable time.
"""

from __future__ import annotations

import math

__all__ = ["LENGTH_RANGE", "MAX_CHAIN_PIECES", "MAX_LAYERS", "MAX_TOTAL_TURNS", "MODULUS_RANGE", "as_number",
           "MAX_INPUT_BYTES", "check_count", "check_in_range", "check_length", "parse_json", "read_input_text",
           "refuse_enum_value", "short_repr", "short_text"]

#: Lengths in m (a nanometre to a thousand kilometres): far from overflow and underflow of
#: the squares and cubes the stiffnesses and areas take.
LENGTH_RANGE = (1e-9, 1e6)

#: Young's modulus in Pa (soft gels to beyond diamond).
MODULUS_RANGE = (1.0, 1e13)

#: Pieces of an arc-chain ring (every joint is a node of the full-ring mesh).
MAX_CHAIN_PIECES = 1000

#: Layers of a coiled ring.
MAX_LAYERS = 8

#: Largest total turning of a ring's tangent, in turns (``layers`` loops of a coil).
MAX_TOTAL_TURNS = 8


def short_repr(value, limit: int = 60) -> str:
    """``repr(value)`` cut to ``limit`` characters (never a whole input structure in a message)."""
    text = repr(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def short_text(text: str, limit: int = 500) -> str:
    """``text`` cut to ``limit`` characters (messages quoted from elsewhere stay readable)."""
    text = str(text)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def as_number(name: str, value) -> float:
    """``float(value)``, or a :class:`ValueError` naming ``name`` for booleans and non-numbers."""
    if isinstance(value, bool):
        raise ValueError(f"{name} must be a number, got {short_repr(value)}")
    try:
        return float(value)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"{name} must be a number, got {short_repr(value)}") from None


def check_in_range(name: str, value, low: float, high: float, unit: str = "", *, open_low: bool = False) -> float:
    """``float(value)`` if it is finite and in ``[low, high]`` (``(low, high]`` if ``open_low``)."""
    v = as_number(name, value)
    ok = math.isfinite(v) and (v > low if open_low else v >= low) and v <= high
    if not ok:
        unit_text = f" {unit}" if unit else ""
        bracket = "(" if open_low else "["
        raise ValueError(f"{name} {short_repr(value)}{unit_text} is outside the allowed range "
                         f"{bracket}{low:g}, {high:g}]{unit_text}")
    return v


def check_length(name: str, value) -> float:
    """A length in m within :data:`LENGTH_RANGE`."""
    return check_in_range(name, value, *LENGTH_RANGE, "m")


def check_count(name: str, value, low: int, high: int) -> int:
    """An integer in ``[low, high]`` (a float with an integral value is accepted, ``12.9`` is not)."""
    integral = isinstance(value, int) or (isinstance(value, float) and math.isfinite(value) and value.is_integer())
    if isinstance(value, bool) or not integral:
        try:
            import numpy as np

            integral = isinstance(value, np.integer)
        except ImportError:  # pragma: no cover
            integral = False
    if isinstance(value, bool) or not integral or not (low <= int(value) <= high):
        raise ValueError(f"{name} {short_repr(value)} is not allowed: it must be an integer in [{low}, {high}]")
    return int(value)


#: Largest input file (ring files, study files, sweep spaces) read, in bytes.
MAX_INPUT_BYTES = 1_000_000


def read_input_text(path, what: str, max_bytes: int = MAX_INPUT_BYTES) -> str:
    """The UTF-8 text of a small input file, or a :class:`ValueError` that says why not.

    Refuses files larger than ``max_bytes``, that cannot be read, that are not UTF-8 or
    that hold NUL characters; nothing of the text is evaluated.
    """
    from pathlib import Path

    path = Path(path)
    try:
        size = path.stat().st_size
        if size > max_bytes:
            raise ValueError(f"{path}: the {what} has {size} bytes; at most {max_bytes} are read")
        data = path.read_bytes()[: max_bytes + 1]
    except OSError as exc:
        raise ValueError(f"{path}: cannot read the {what} ({exc.strerror or exc})") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: the {what} is not UTF-8 text (byte {exc.start})") from None
    if "\x00" in text:
        raise ValueError(f"{path}: the {what} holds NUL characters; it is not a text file")
    return text


def parse_json(text: str, where: str):
    """``json.loads(text)`` with the errors of malformed or too deeply nested input as :class:`ValueError`."""
    import json

    try:
        return json.loads(text)
    except RecursionError:
        raise ValueError(f"{where}: the JSON is nested too deeply") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"{where}: not valid JSON ({exc.msg} at line {exc.lineno}, column {exc.colno})") from None


def refuse_enum_value(cls, value):
    """``_missing_`` of the package's enums: a :class:`ValueError` that lists the allowed values."""
    raise ValueError(f"{short_repr(value)} is not a valid {cls.__name__}; allowed: "
                     f"{', '.join(str(member.value) for member in cls)}")


#: Layer counts a coiled polygon ring may have (each layer is loaded at its corner A).
LAYER_COUNTS = (1, 2)


def format_range(low: float, high: float, digits: int = 4) -> str:
    """``[low, high]`` printed with ``digits`` decimals, rounded inward: every printed value is admissible."""
    scale = 10.0 ** digits
    return f"[{math.ceil(low * scale) / scale:.{digits}f}, {math.floor(high * scale) / scale:.{digits}f}]"
