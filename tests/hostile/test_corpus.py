"""The reliability review's bad inputs, one by one: each ends in a clear error, never a traceback.

The corpus is :mod:`tests.hostile.cases`; every case must exit with its status (2: bad
input, named, with what is allowed), print the words that name the problem, write no
traceback, and answer within its time bound.
"""

from __future__ import annotations

import pytest

from .cases import CLI_CASES, prepare, run_cli


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return prepare(tmp_path_factory.mktemp("hostile"))


@pytest.mark.parametrize("name, args, code, words", CLI_CASES, ids=[c[0] for c in CLI_CASES])
def test_bad_input_is_a_clear_error(folder, name, args, code, words):
    args = [a.replace("{tmp}", str(folder)) for a in args]
    exit_code, output, outcome = run_cli(args, seconds=60)
    assert outcome != "traceback", output
    assert "Traceback" not in output
    assert exit_code == code, output
    assert words in output, output
    # a message, not a Python repr of a whole structure
    assert max(len(line) for line in output.splitlines()) < 2000
