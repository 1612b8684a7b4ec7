"""Tests of ringfold.plotting: the content of the figures (data, labels, markers), not pixels."""

import math

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from ringfold import analysis, plotting  # noqa: E402
from ringfold.fold import fold  # noqa: E402
from ringfold.geometry import PolygonRing  # noqa: E402
from ringfold.plotting import find_artists  # noqa: E402
from ringfold.plotting.style import (CENTRELINE_SUBDIVISIONS, PATH_SUBDIVISIONS, U_LABEL, V_LABEL,  # noqa: E402
                                     outline_centroid, path_curve, plane_outline)


@pytest.fixture(scope="module")
def concave():
    return fold(PolygonRing(6, -1.8))


@pytest.fixture(scope="module")
def straight():
    return fold(PolygonRing(6, 0.0))


def _only(ax, gid):
    found = find_artists(ax, gid)
    assert len(found) == 1, f"expected one artist tagged {gid!r}, found {len(found)}"
    return found[0]


def _legend_texts(ax):
    legend = ax.get_legend()
    assert legend is not None
    return [t.get_text() for t in legend.get_texts()]


def _closed_centreline(result, index):
    """The drawn 3-D centreline: resampled, closed, centred on its centroid."""
    pts = result.configuration(index).resampled(CENTRELINE_SUBDIVISIONS) / result.ring.R0
    closed = np.vstack([pts, pts[:1]])
    return closed - outline_centroid(closed)


# --- moment ----------------------------------------------------------------------------

def test_moment_returns_figure_with_labelled_axes(concave):
    fig = plotting.plot_moment(concave)
    assert isinstance(fig, Figure)
    (ax,) = fig.axes
    assert r"\theta" in ax.get_xlabel() and "rad" in ax.get_xlabel()
    assert r"\bar M" in ax.get_ylabel() and "GJ" in ax.get_ylabel() and "R_0" in ax.get_ylabel()
    np.testing.assert_allclose(ax.get_xticks(), np.arange(5) * math.pi / 4)
    labels = [t.get_text() for t in ax.get_xticklabels()]
    assert labels[0] == "$0$" and labels[-1] == r"$\pi$" and all(r"\pi" in s for s in labels[1:])
    assert ax.get_xlim() == (0.0, pytest.approx(math.pi))


def test_moment_line_passes_through_the_stored_path(concave):
    ax = plotting.plot_moment(concave).axes[0]
    line = _only(ax, "moment")
    x, y = line.get_xdata(), line.get_ydata()
    # every PATH_SUBDIVISIONS-th drawn point is a path point, exactly (the Hermite basis is 1, 0 at u = 0)
    np.testing.assert_array_equal(x[::PATH_SUBDIVISIONS], concave.path.theta)
    np.testing.assert_array_equal(y[::PATH_SUBDIVISIONS], concave.path.moment_bar)
    zero = _only(ax, "zero-line")
    np.testing.assert_array_equal(zero.get_ydata(), [0.0, 0.0])


def test_moment_marks_snapping_point(concave):
    ax = plotting.plot_moment(concave).axes[0]
    snap = analysis.snapping_point(concave)
    assert snap.interior
    marker = _only(ax, "snapping-point")
    np.testing.assert_array_equal(marker.get_xdata(), [snap.theta])
    np.testing.assert_array_equal(marker.get_ydata(), [snap.moment_bar])


def test_moment_overlay_on_given_axes(concave, straight):
    fig = Figure()
    ax = fig.add_subplot()
    assert plotting.plot_moment(concave, ax=ax, label="concave") is ax
    assert plotting.plot_moment(straight, ax=ax, label="straight") is ax
    lines = find_artists(ax, "moment")
    assert [line.get_label() for line in lines] == ["concave", "straight"]
    np.testing.assert_array_equal(lines[1].get_ydata()[::PATH_SUBDIVISIONS], straight.path.moment_bar)
    assert lines[0].get_color() != lines[1].get_color()
    texts = _legend_texts(ax)
    assert "concave" in texts and "straight" in texts
    assert len(find_artists(ax, "zero-line")) == 1
    assert len(find_artists(ax, "snapping-point")) == 2


# --- energy ----------------------------------------------------------------------------

def test_energy_curve_and_force_free_reference(concave):
    fig = plotting.plot_energy(concave, label="concave")
    ax = fig.axes[0]
    assert r"\bar U" in ax.get_ylabel() and "GJ" in ax.get_ylabel()
    assert r"\theta" in ax.get_xlabel()
    line = _only(ax, "energy")
    np.testing.assert_array_equal(line.get_xdata()[::PATH_SUBDIVISIONS], concave.path.theta)
    np.testing.assert_array_equal(line.get_ydata()[::PATH_SUBDIVISIONS], concave.path.energy_bar)
    ref = _only(ax, "force-free-energy")
    expected = 8 * math.pi**2 * concave.stiffness.alpha * concave.ring.R0 / concave.ring.length
    assert ref.get_linestyle() == "--"
    np.testing.assert_allclose(ref.get_ydata(), [expected, expected], rtol=1e-14)
    assert expected == pytest.approx(analysis.summarize(concave).energy_at_pi_force_free, rel=1e-14)
    assert "concave" in _legend_texts(ax)


def test_energy_marks_unloaded_equilibria(concave):
    ax = plotting.plot_energy(concave).axes[0]
    eqs = analysis.unloaded_equilibria(concave)
    stable = [e for e in eqs if e.stable]
    unstable = [e for e in eqs if not e.stable]
    assert len(stable) == 2 and len(unstable) == 1  # bistable hexagon
    filled = _only(ax, "stable-equilibrium")
    hollow = _only(ax, "unstable-equilibrium")
    np.testing.assert_array_equal(filled.get_xdata(), [e.theta for e in stable])
    np.testing.assert_array_equal(filled.get_ydata(), [e.energy_bar for e in stable])
    np.testing.assert_array_equal(hollow.get_xdata(), [e.theta for e in unstable])
    np.testing.assert_array_equal(hollow.get_ydata(), [e.energy_bar for e in unstable])
    assert hollow.get_markerfacecolor() == "none"
    assert filled.get_markerfacecolor() != "none"


# --- shapes ----------------------------------------------------------------------------

def test_shapes_centrelines_in_their_planes_in_units_of_R0(concave):
    fig = plotting.plot_shapes(concave)
    ax = fig.axes[0]
    deployed = _only(ax, "deployed")
    folded = _only(ax, "folded")
    for line, index in ((deployed, 0), (folded, len(concave.path) - 1)):
        expected = plane_outline(concave, index)
        np.testing.assert_array_equal(line.get_xdata(), expected[:, 0])
        np.testing.assert_array_equal(line.get_ydata(), expected[:, 1])
        # drawn in its own plane: the in-plane distances are those of the 3-D centreline
        nodes3 = _closed_centreline(concave, index)
        np.testing.assert_allclose(np.linalg.norm(np.diff(expected, axis=0), axis=1),
                                   np.linalg.norm(np.diff(nodes3, axis=0), axis=1), atol=0.05)
    # the deployed hexagon is about R0 in size (1.87 R0 corner to corner); the folded ring packs inside it
    assert np.ptp(deployed.get_xdata()) == pytest.approx(1.87, abs=0.02)
    for get in ("get_xdata", "get_ydata"):
        d, f = getattr(deployed, get)(), getattr(folded, get)()
        assert d.min() < f.min() and f.max() < d.max()
    # the folded straight-line loops lie along the horizontal axis
    assert np.ptp(folded.get_xdata()) > 5 * np.ptp(folded.get_ydata())
    assert ax.get_aspect() == 1.0
    assert ax.get_xlabel() == U_LABEL and ax.get_ylabel() == V_LABEL


def test_shapes_title_gives_loops_and_packing(straight):
    ax = plotting.plot_shapes(straight).axes[0]
    shape = analysis.folded_shape(straight)
    title = ax.get_title()
    assert f"{shape.loops} loops" in title
    assert f"{shape.packing_ratio:.3f}" in title
    folded = plane_outline(straight, -1)
    n = len(straight.node_s)
    marks = _only(ax, "loading-points")
    np.testing.assert_array_equal(marks.get_xdata(), folded[[0, CENTRELINE_SUBDIVISIONS * (n // 2)], 0])
    assert marks.get_xdata()[0] > 0  # corner A on the positive side of u


def test_shapes_on_given_axes_returns_axes(straight):
    ax = Figure().add_subplot()
    assert plotting.plot_shapes(straight, ax=ax) is ax


# --- 3D --------------------------------------------------------------------------------

def test_snapshots_panels_and_titles(straight):
    thetas = [0.0, math.pi / 3, math.pi]
    fig = plotting.plot_snapshots(straight, thetas=thetas)
    assert isinstance(fig, Figure)
    axes = fig.axes
    assert len(axes) == len(thetas)
    assert all(ax.name == "3d" for ax in axes)
    step = np.max(np.diff(straight.path.theta))
    for ax, theta in zip(axes, thetas):
        index = straight.index_at(theta)
        drawn = straight.path.theta[index]
        assert abs(drawn - theta) <= step
        assert ax.get_title() == rf"$\theta = {math.degrees(drawn):.0f}^\circ$"
        line = _only(ax, "centreline")
        x, y, z = line.get_data_3d()
        expected = _closed_centreline(straight, index)
        np.testing.assert_array_equal(np.column_stack([x, y, z]), expected)
        centre = outline_centroid(np.vstack([straight.configuration(index).resampled(CENTRELINE_SUBDIVISIONS),
                                             straight.configuration(index).resampled(CENTRELINE_SUBDIVISIONS)[:1]])
                                  / straight.ring.R0)
        pts = straight.configuration(index).points / straight.ring.R0 - centre
        mx, my, mz = _only(ax, "loading-points").get_data_3d()
        np.testing.assert_allclose(np.column_stack([mx, my, mz]), pts[[0, len(pts) // 2]], atol=1e-15)
    limits = {(ax.get_xlim(), ax.get_ylim(), ax.get_zlim()) for ax in axes}
    assert len(limits) == 1
    (xl, yl, zl), = limits
    assert xl == yl == zl and xl[1] > 1.0  # the hexagon reaches 1.025 R0 on E3


def test_snapshots_default_angles_and_ribbon(concave):
    fig = plotting.plot_snapshots(concave, ribbon=True)
    assert len(fig.axes) == 5
    expected = np.linspace(0.0, concave.path.theta[-1], 5)
    titles = [ax.get_title() for ax in fig.axes]
    for title, theta in zip(titles, expected):
        drawn = concave.path.theta[concave.index_at(theta)]
        assert title == rf"$\theta = {math.degrees(drawn):.0f}^\circ$"
    assert titles[0] == r"$\theta = 0^\circ$" and titles[-1] == r"$\theta = 180^\circ$"
    assert all(len(find_artists(ax, "ribbon")) == 1 for ax in fig.axes)


def test_fold_report_layout(concave):
    fig = plotting.plot_fold_report(concave)
    assert len(fig.axes) == 4
    names = [ax.name for ax in fig.axes]
    assert names == ["rectilinear", "rectilinear", "rectilinear", "3d"]
    assert find_artists(fig.axes[0], "moment") and find_artists(fig.axes[1], "energy")
    assert find_artists(fig.axes[2], "folded") and find_artists(fig.axes[3], "centreline")
    fig.canvas.draw()  # lays out (constrained) and renders without warnings


# --- files -----------------------------------------------------------------------------

def test_save_figures_writes_pngs(straight, tmp_path):
    folder = tmp_path / "figures" / "hexagon"
    paths = plotting.save_figures(straight, folder)
    assert set(paths) == {"moment", "energy", "shapes", "snapshots"}
    for name, path in paths.items():
        assert path == folder / f"{name}.png"
        data = path.read_bytes()
        assert len(data) > 1000
        assert data[:8] == b"\x89PNG\r\n\x1a\n"


def test_empty_path_is_refused(straight):
    import dataclasses

    empty_path = dataclasses.replace(straight.path, **{f.name: getattr(straight.path, f.name)[:0]
                                                       for f in dataclasses.fields(straight.path)
                                                       if getattr(straight.path, f.name) is not None})
    empty = dataclasses.replace(straight, path=empty_path)
    with pytest.raises(ValueError, match="empty path"):
        plotting.plot_moment(empty)


def test_core_package_does_not_import_plotting():
    import subprocess
    import sys

    code = "import sys, ringfold, ringfold.analysis, ringfold.fold; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_axes_type_returned_when_given(concave):
    ax = Figure().add_subplot()
    assert isinstance(plotting.plot_energy(concave, ax=ax), Axes)


def test_figures_drawn_in_a_forked_copy_are_the_same_files(straight, tmp_path, monkeypatch):
    """``processes=2`` draws the snapshots in a forked child: byte-for-byte the files of the
    sequential run; and when the child fails, the parent draws its figure itself."""
    import os

    from ringfold.plotting import fold as plotting_fold

    monkeypatch.setattr(plotting_fold, "_can_fork", lambda: True)
    sequential = plotting.save_figures(straight, tmp_path / "one")
    forked = plotting.save_figures(straight, tmp_path / "two", processes=2)
    assert {name: p.read_bytes() for name, p in sequential.items()} == \
        {name: p.read_bytes() for name, p in forked.items()}

    def failing_child(result, makers, paths):
        pid = os.fork()
        if pid == 0:
            os._exit(1)
        return pid

    monkeypatch.setattr(plotting_fold, "_fork_drawing", failing_child)
    recovered = plotting.save_figures(straight, tmp_path / "three", processes=2)
    assert recovered["snapshots"].read_bytes() == sequential["snapshots"].read_bytes()
