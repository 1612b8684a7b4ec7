"""The fold command's figure process: the same files as drawing in process, and a clean fallback.

The tests that fork a figure process, or check that none is left, are marked ``alone``:
they run in a process without other threads (under pytest-xdist a fresh pytest process,
see ``tests/conftest.py``), so the command always forks there.
"""

import os
import subprocess
import sys

import pytest
from click.testing import CliRunner

import ringfold.cli.figures as figures
from ringfold import PolygonRing, fold
from ringfold.cli import main
from ringfold.plotting import save_figures

NAMES = ("moment.png", "energy.png", "shapes.png", "snapshots.png")


def _no_children_left() -> bool:
    try:
        os.waitpid(-1, os.WNOHANG)
    except ChildProcessError:
        return True
    return False


def _watch_draw(monkeypatch) -> list:
    """Record each ``FigureProcess.draw``'s outcome: ``"drawn"`` or the exception it raised."""
    outcomes = []
    draw = figures.FigureProcess.draw

    def watched(self, *args, **kwargs):
        try:
            out = draw(self, *args, **kwargs)
        except RuntimeError as exc:
            outcomes.append(exc)
            raise
        outcomes.append("drawn")
        return out

    monkeypatch.setattr(figures.FigureProcess, "draw", watched)
    return outcomes


def _run_fold(folder):
    res = CliRunner().invoke(main, ["fold", "--polygon", "6", "--out", str(folder), "--quiet"],
                             catch_exceptions=False)
    assert res.exit_code == 0, res.output


def _same_files_as_drawn_here(folder, reference):
    save_figures(fold(PolygonRing(6, 0.0)), reference)
    for name in NAMES:
        assert (folder / name).read_bytes() == (reference / name).read_bytes(), name


@pytest.mark.alone
def test_the_commands_figure_process_draws_the_files_drawn_in_process(tmp_path, monkeypatch):
    outcomes = _watch_draw(monkeypatch)
    _run_fold(tmp_path / "cli")
    assert outcomes == ["drawn"]  # the figure process drew them, not the fallback
    _same_files_as_drawn_here(tmp_path / "cli", tmp_path / "here")
    assert _no_children_left()


def test_a_real_command_line_run_writes_its_figures(tmp_path):
    run = subprocess.run([sys.executable, "-m", "ringfold.cli", "fold", "--polygon", "6", "--out",
                          str(tmp_path / "cli"), "--quiet"], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    _same_files_as_drawn_here(tmp_path / "cli", tmp_path / "here")


def test_figures_are_drawn_in_process_when_there_is_no_figure_process(tmp_path, monkeypatch):
    monkeypatch.setattr(figures.FigureProcess, "start", classmethod(lambda cls: None))
    outcomes = _watch_draw(monkeypatch)
    _run_fold(tmp_path)
    assert outcomes == []
    _same_files_as_drawn_here(tmp_path, tmp_path / "reference")


@pytest.mark.alone
def test_figures_are_drawn_in_process_when_the_figure_process_fails(tmp_path, monkeypatch):

    def broken(job_fd, answer_fd):
        raise RuntimeError("no matplotlib here")

    monkeypatch.setattr(figures, "_serve", broken)
    outcomes = _watch_draw(monkeypatch)
    _run_fold(tmp_path)
    assert len(outcomes) == 1 and isinstance(outcomes[0], RuntimeError)  # it failed, and the command drew
    _same_files_as_drawn_here(tmp_path, tmp_path / "reference")
    assert _no_children_left()


@pytest.mark.alone
def test_a_command_that_stops_early_leaves_no_figure_process(tmp_path):
    res = CliRunner().invoke(main, ["fold", "--polygon", "6", "--curvature", "9", "--out", str(tmp_path)])
    assert res.exit_code == 2 and "curvature" in res.output
    assert _no_children_left()
    assert not any(tmp_path.glob("*.png"))


@pytest.mark.alone
def test_a_figure_process_that_never_answers_is_stopped_and_the_figures_drawn_here(tmp_path, monkeypatch):
    def stuck(job_fd, answer_fd):
        os.read(job_fd, 1)
        import time

        time.sleep(60)

    monkeypatch.setattr(figures, "_serve", stuck)
    process = figures.FigureProcess.start()
    assert process is not None  # an alone test's process has no other thread: it forks
    result = fold(PolygonRing(6, 0.0))
    with pytest.raises(RuntimeError, match="no answer in 0.5 s"):
        process.draw(result, tmp_path, timeout=0.5)
    assert _no_children_left()
