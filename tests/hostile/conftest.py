"""The hostile-input suite's session summary: how many inputs were tried and how they ended.

The cases assert, one by one, that none ends in a traceback or a hang
(:mod:`tests.hostile.tally` keeps the counts).
"""

from __future__ import annotations

import collections

from .tally import _TALLY


def pytest_terminal_summary(terminalreporter):
    if not _TALLY:
        return
    total = sum(_TALLY.values())
    by_kind = collections.Counter()
    by_outcome = collections.Counter()
    for (kind, outcome), n in _TALLY.items():
        by_kind[kind] += n
        by_outcome[outcome] += n
    terminalreporter.write_line(
        f"hostile inputs tried: {total} ({by_kind['cli']} command lines, {by_kind['api']} API calls): "
        f"{by_outcome['result']} results, {by_outcome['clear error']} clear errors, "
        f"{by_outcome['traceback']} tracebacks, {by_outcome['hang']} hangs")
