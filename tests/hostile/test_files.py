"""Nothing half-written, nothing written through a link, nothing outside ``--out``.

Every output goes through :func:`ringfold.files.atomic_path`: a temporary file in the same
folder, flushed, given the user's permissions, then renamed over the target.
"""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path

import pytest

from ringfold.files import TEMPORARY_SUFFIX, atomic_path, remove_stale_temporaries, write_text_atomic
from ringfold.sweep import GridSpace, run_sweep

from .cases import cwd, files_under, run_cli


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    target = write_text_atomic(tmp_path / "summary.json", "old\n")
    with pytest.raises(OSError, match="No space left"):
        with atomic_path(target) as tmp:
            tmp.write_text("half of the new")
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))  # the disk fills up mid-write
    assert target.read_text() == "old\n"
    assert files_under(tmp_path) == {"summary.json"}


def test_an_existing_symlink_is_replaced_not_written_through(tmp_path):
    elsewhere = tmp_path / "elsewhere.csv"
    elsewhere.write_text("precious\n")
    link = tmp_path / "out" / "curves.csv"
    link.parent.mkdir()
    link.symlink_to(elsewhere)
    code, output, _ = run_cli(["fold", "--json", "--no-figures", "--out", str(tmp_path / "out")])
    assert code == 0, output
    assert elsewhere.read_text() == "precious\n"
    assert not link.is_symlink() and link.read_text().startswith("theta,")


def test_files_get_the_users_permissions(tmp_path):
    old = os.umask(0o022)
    try:
        path = write_text_atomic(tmp_path / "a.txt", "x")
    finally:
        os.umask(old)
    assert stat.S_IMODE(path.stat().st_mode) == 0o644  # 0666 less the umask (mkstemp alone gives 0600)


def test_stale_temporaries_are_cleaned_and_user_files_kept(tmp_path):
    stale = tmp_path / f".store.nc.abc123{TEMPORARY_SUFFIX}"
    stale.write_text("left by a killed run")
    mine = tmp_path / "notes.tmp"
    mine.write_text("a user's own file")
    assert remove_stale_temporaries(tmp_path) == 1
    assert not stale.exists() and mine.exists()
    # a sweep cleans its own folders when it starts
    parts = tmp_path / "s.nc.parts"
    parts.mkdir()
    (parts / f".x.json.zz{TEMPORARY_SUFFIX}").write_text("{")
    (tmp_path / f".s.nc.zz{TEMPORARY_SUFFIX}").write_text("")
    run_sweep(GridSpace({"curvature": [0.0]}), tmp_path / "s.nc", backend="serial")
    assert not list(tmp_path.rglob(f"*{TEMPORARY_SUFFIX}"))


def test_nothing_is_written_outside_out(tmp_path):
    work = tmp_path / "work"
    work.mkdir()
    with cwd(work):
        for args in (["fold", "--out", "o1"], ["fold", "--model", "der", "--nodes", "60", "--json", "--out", "o2"],
                     ["sweep", "--curvature", "-1,0", "--serial", "--quiet", "--out", "o3/s.nc"],
                     ["fold", "--polygon", "5", "--out", "o4"]):
            code, output, outcome = run_cli(args)
            assert outcome != "traceback", output
    top = {p.name for p in work.iterdir()}
    assert top <= {"o1", "o2", "o3"}, top  # the refused fold (odd polygon) created nothing
    assert not [p for p in work.rglob("*") if p.name.endswith(TEMPORARY_SUFFIX)]


def test_a_corrupt_journal_part_is_named_and_recomputed(tmp_path):
    store = tmp_path / "s.nc"
    code, output, _ = run_cli(["sweep", "--curvature", "-1,0", "--serial", "--quiet", "--no-map", "--out", str(store)])
    assert code == 0, output
    part = sorted(Path(str(store) + ".parts").glob("*.json"))[0]
    text = part.read_text()
    import json

    doc = json.loads(text)
    doc["record"]["loops"] = "abc"
    part.write_text(json.dumps(doc))
    code, output, outcome = run_cli(["sweep", "--curvature", "-1,0", "--serial", "--no-map", "--out", str(store)])
    assert outcome != "traceback" and code == 0, output
    assert part.name in output and "loops" in output and "folded again" in output
    assert json.loads(part.read_text())["record"]["loops"] == 3
