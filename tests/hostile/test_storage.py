"""Caches and stored folds are data: a crafted pickle or a foreign file is never executed.

A pickle can run any code when it is loaded. The payloads here would create a marker
file if anything unpickled them; the tests put them where ringfold reads stored folds
(a study's cache, the folders and files ``ringfold export`` reads) and check that the
marker never appears, that the file is reported, and that the fold is computed again.
"""

from __future__ import annotations

import json
import pickle
import zipfile
from pathlib import Path

import numpy as np
import pytest

from ringfold import PolygonRing, fold
from ringfold.archive import SUFFIX, ArchiveError, read_fold, write_fold
from ringfold.results import Model
from ringfold.studies import JobSource, Study, StudyCase, run_study

from .cases import run_cli
from .tally import tally


class _Payload:
    """Unpickling this creates ``marker``: the proof that something executed it."""

    def __init__(self, marker: Path):
        self.marker = str(marker)

    def __reduce__(self):
        return (Path.touch, (Path(self.marker),))


def _crafted_files(folder: Path, stem: str, marker: Path) -> list[Path]:
    """A raw pickle under the cache's own name, and an .npz whose member is a pickled object."""
    folder.mkdir(parents=True, exist_ok=True)
    raw = folder / f"{stem}{SUFFIX}"
    raw.write_bytes(pickle.dumps(_Payload(marker)))
    legacy = folder / f"{stem}.pkl"
    legacy.write_bytes(pickle.dumps(_Payload(marker)))
    npz = folder / f"other{SUFFIX}"
    np.savez(npz, meta=np.array([_Payload(marker)], dtype=object))  # savez pickles object arrays
    return [raw, legacy, npz]


def _tiny_study() -> Study:
    return Study("tiny", "tiny", (StudyCase("c = 0", PolygonRing(6, 0.0), (Model.ROD,)),))


def test_a_crafted_pickle_in_a_study_cache_is_reported_and_recomputed_not_executed(tmp_path):
    marker = tmp_path / "EXECUTED"
    study = _tiny_study()
    key = study.jobs()[0].key
    _crafted_files(tmp_path / "out" / "cache", key, marker)
    run = run_study(study, tmp_path / "out", workers=1)
    outcome = run.outcomes[0]
    tally("api", "clear error")
    assert not marker.exists(), "a crafted pickle was executed"
    assert outcome.source is JobSource.COMPUTED and outcome.result.status.ok
    assert "not usable" in outcome.note and "computed again" in outcome.note
    # the cache now holds the fold as data, readable without pickle
    assert read_fold(tmp_path / "out" / "cache" / f"{key}{SUFFIX}").ring == study.cases[0].ring


def test_export_skips_and_reports_pickles_and_foreign_files(tmp_path):
    marker = tmp_path / "EXECUTED"
    cache = tmp_path / "study" / "cache"
    _crafted_files(cache, "crafted", marker)
    write_fold(fold(PolygonRing(6, -1.8)), cache / f"good{SUFFIX}")
    code, output, outcome = run_cli(["export", str(tmp_path / "study"), "--out", str(tmp_path / "export"),
                                     "--format", "netcdf"])
    assert not marker.exists(), "ringfold export executed a crafted pickle"
    assert outcome != "traceback" and code == 1, output
    assert "skipped" in output and "crafted.pkl" in output and "pickles are never read" in output
    assert "other.fold.npz" in output  # the object-array .npz is reported, not loaded
    assert len(list((tmp_path / "export").glob("*.nc"))) == 1  # the good fold is exported
    code, output, _ = run_cli(["export", str(cache / "crafted.pkl"), "--out", str(tmp_path / "e2")])
    assert code == 2 and "not a stored fold" in output and not marker.exists()


@pytest.fixture(scope="module")
def stored(tmp_path_factory):
    path = tmp_path_factory.mktemp("stored") / f"hexagon{SUFFIX}"
    return write_fold(fold(PolygonRing(6, -1.8)), path)


def _rewrite_meta(source: Path, target: Path, change) -> Path:
    """A copy of a stored fold whose JSON document is changed by ``change(document)``."""
    with np.load(source) as data:
        arrays = {k: data[k] for k in data.files}
    document = json.loads(arrays.pop("meta").tobytes().decode())
    change(document)
    meta = np.frombuffer(json.dumps(document).encode(), dtype=np.uint8)
    np.savez(target, meta=meta, **arrays)
    return target


@pytest.mark.parametrize("name, make, words", [
    ("truncated", lambda src, dst: dst.write_bytes(src.read_bytes()[: src.stat().st_size // 2]), "not a stored fold"),
    ("not a zip", lambda src, dst: dst.write_text("hello"), "not a stored fold"),
    ("foreign type", lambda src, dst: _rewrite_meta(src, dst, lambda d: d["result"].update({"$type": "Popen"})),
     "not allowed"),
    ("other version", lambda src, dst: _rewrite_meta(src, dst, lambda d: d.update(format_version=99)), "version"),
    ("other format", lambda src, dst: _rewrite_meta(src, dst, lambda d: d.update(format="x")), "not a ringfold-fold"),
    ("bad shape", lambda src, dst: _rewrite_meta(
        src, dst, lambda d: d["result"]["fields"].update(node_s=d["result"]["fields"]["path"]["fields"]["theta"])),
     "shape"),
    ("compressed", lambda src, dst: _recompress(src, dst), "compressed"),
])
def test_foreign_or_corrupt_stored_folds_are_refused_with_a_reason(stored, tmp_path, name, make, words):
    target = tmp_path / f"bad{SUFFIX}"
    make(stored, target)
    with pytest.raises(ArchiveError, match=words):
        read_fold(target)
    tally("api", "clear error")


def _recompress(source: Path, target: Path) -> None:
    """A zip bomb's first step: members deflated (a stored fold is written uncompressed)."""
    with zipfile.ZipFile(source) as zin, zipfile.ZipFile(target, "w", compression=zipfile.ZIP_DEFLATED) as zout:
        for info in zin.infolist():
            zout.writestr(info.filename, zin.read(info.filename))


def test_a_stored_fold_reads_back_equal(stored):
    result, again = fold(PolygonRing(6, -1.8)), read_fold(stored)
    assert again.ring == result.ring and again.options == result.options and again.status is result.status
    assert again.model is result.model and isinstance(again.options.symmetric_end, type(result.options.symmetric_end))
    assert np.array_equal(again.points, result.points) and np.array_equal(again.path.moment_bar, result.path.moment_bar)
    assert again.special_points == result.special_points and again.version == result.version
