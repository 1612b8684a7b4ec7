"""The fold command's figure process: the same files as drawing in process, and a clean fallback."""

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


def test_the_commands_figure_process_draws_the_files_drawn_in_process(tmp_path):
    # a real command-line process (its figure process is forked before the fold)
    run = subprocess.run([sys.executable, "-m", "ringfold.cli", "fold", "--polygon", "6", "--out",
                          str(tmp_path / "cli"), "--quiet"], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    save_figures(fold(PolygonRing(6, 0.0)), tmp_path / "here")
    for name in NAMES:
        assert (tmp_path / "cli" / name).read_bytes() == (tmp_path / "here" / name).read_bytes(), name


@pytest.mark.parametrize("how", ["no process", "process fails"])
def test_figures_are_drawn_in_process_when_the_figure_process_is_missing_or_fails(tmp_path, monkeypatch, how):
    if how == "no process":
        monkeypatch.setattr(figures.FigureProcess, "start", classmethod(lambda cls: None))
    started = []
    if how == "process fails":
        def broken(job_fd, answer_fd):
            raise RuntimeError("no matplotlib here")

        monkeypatch.setattr(figures, "_serve", broken)
        start = figures.FigureProcess.start
        monkeypatch.setattr(figures.FigureProcess, "start", classmethod(lambda cls: started.append(start()) or
                                                                        started[-1]))
    res = CliRunner().invoke(main, ["fold", "--polygon", "6", "--out", str(tmp_path), "--quiet"],
                             catch_exceptions=False)
    assert res.exit_code == 0, res.output
    if how == "process fails" and started[0] is None:
        pytest.skip("another thread runs in this test process: no figure process to fail")
    reference = tmp_path / "reference"
    save_figures(fold(PolygonRing(6, 0.0)), reference)
    for name in NAMES:
        assert (tmp_path / name).read_bytes() == (reference / name).read_bytes(), name
    assert _no_children_left()


def test_a_command_that_stops_early_leaves_no_figure_process(tmp_path):
    res = CliRunner().invoke(main, ["fold", "--polygon", "6", "--curvature", "9", "--out", str(tmp_path)])
    assert res.exit_code == 2 and "curvature" in res.output
    assert _no_children_left()
    assert not any(tmp_path.glob("*.png"))


def test_a_figure_process_that_never_answers_is_stopped_and_the_figures_drawn_here(tmp_path, monkeypatch):
    def stuck(job_fd, answer_fd):
        os.read(job_fd, 1)
        import time

        time.sleep(60)

    monkeypatch.setattr(figures, "_serve", stuck)
    process = figures.FigureProcess.start()
    if process is None:
        pytest.skip("another thread runs in this test process: no figure process")
    result = fold(PolygonRing(6, 0.0))
    with pytest.raises(RuntimeError, match="no answer in 0.5 s"):
        process.draw(result, tmp_path, timeout=0.5)
    assert _no_children_left()
