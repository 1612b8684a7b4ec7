"""The shared figure style (issue 13, item 6): one orientation and naming of shapes, centred
shapes, one naming table for models and one label table, Hermite curves without kinks,
integer axes, broken lines at a change of classification, titles from the values run, the
A/B names apart, a difference panel in the comparison, a large GIF."""

import math

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
import xarray as xr  # noqa: E402

from ringfold import analysis, plotting  # noqa: E402
from ringfold.fold import fold  # noqa: E402
from ringfold.geometry import PolygonRing  # noqa: E402
from ringfold.plotting import find_artists  # noqa: E402
from ringfold.plotting import study as study_plots  # noqa: E402
from ringfold.plotting.compare import plot_comparison  # noqa: E402
from ringfold.plotting.design_maps import design_map  # noqa: E402
from ringfold.plotting.style import (LABELS, MODEL_LABELS, PATH_SUBDIVISIONS, U_LABEL, V_LABEL,  # noqa: E402
                                     design_title, format_values, outline_centroid, path_curve)
from ringfold.results import Model  # noqa: E402
from tests.support import LABELS as CASES  # noqa: E402
from tests.support import reduced_run  # noqa: E402

#: Strings of the old figures that the shared tables replace: they must appear in no figure.
OLD_NAMES = ("der/fe", "M_bar", "U_bar", "full ring model", "rod model", "R0/Rn")


@pytest.fixture(scope="module")
def concave():
    return fold(PolygonRing(6, -1.8))


@pytest.fixture(scope="module")
def clamped():
    """The study's "c = -2.1" hexagon as the package runs it (its concave limit, -2.0944)."""
    from ringfold.geometry import admissible_curvature_range

    return fold(PolygonRing(6, admissible_curvature_range(6, "source")[0]))


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return reduced_run(tmp_path_factory)[0]


@pytest.fixture(scope="module")
def models(run):
    """The rod and the (coarse) full-ring fold of the concave hexagon, from the reduced study."""
    return {"rod": run.result("c = -1.8", Model.ROD), "der": run.result("c = -1.8", Model.DER)}


@pytest.fixture(scope="module")
def square():
    """The double-layer square of the bug report, on a coarse full-ring mesh (160 nodes)."""
    from ringfold import DEROptions
    from ringfold.geometry import CoiledPolygonRing

    return fold(CoiledPolygonRing(4, 2, -1.0), model=Model.DER, options=DEROptions(nodes=160, stability=False))


def _texts(fig) -> list[str]:
    """Every text a figure shows: titles, axis labels, tick labels, legends, annotations."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig).draw()  # tick labels are made when drawn
    out = [t.get_text() for t in fig.findobj(matplotlib.text.Text)]
    return [t for t in out if t]


def _drawn_centroid(line) -> np.ndarray:
    closed = np.column_stack([line.get_xdata(), line.get_ydata()])
    return outline_centroid(closed)


def _no_old_names(fig) -> None:
    for text in _texts(fig):
        for old in OLD_NAMES:
            assert old not in text, f"{old!r} in the figure text {text!r}"


# --- one orientation, naming and centring of 2-D shapes ----------------------------------

def test_fold_study_and_compare_draw_shapes_centred_on_shared_axes(concave, run, models):
    # a centroid within 1e-12 R0 of the origin: the outline is moved by its own centroid, the
    # only error left is round-off (the ring is ~1 R0 in size)
    fig = plotting.plot_shapes(concave)
    ax = fig.axes[0]
    assert (ax.get_xlabel(), ax.get_ylabel()) == (U_LABEL, V_LABEL)
    for gid in ("deployed", "folded"):
        np.testing.assert_allclose(_drawn_centroid(find_artists(ax, gid)[0]), 0.0, atol=1e-12)
    assert ax.get_xlim() == pytest.approx(tuple(-x for x in ax.get_ylim()[::-1]))  # framed about the origin

    grid = study_plots.plot_shape_grid(run)
    axes = np.array(grid.axes).reshape(2, len(CASES))
    assert axes[-1, 0].get_xlabel() == U_LABEL
    assert axes[0, 0].get_ylabel().endswith(V_LABEL) and axes[1, 0].get_ylabel().endswith(V_LABEL)
    for ax in axes.flat:
        for line in ax.get_lines():
            np.testing.assert_allclose(_drawn_centroid(line), 0.0, atol=1e-12)

    comparison = plot_comparison(models)
    shapes = next(ax for ax in comparison.axes if find_artists(ax, "folded"))
    assert shapes.get_xlabel() == U_LABEL and shapes.get_ylabel().startswith(V_LABEL)
    for line in find_artists(shapes, "folded"):
        np.testing.assert_allclose(_drawn_centroid(line), 0.0, atol=1e-12)
        # the same orientation as the fold figure: long axis horizontal
        assert np.ptp(line.get_xdata()) > 5 * np.ptp(line.get_ydata())
    # the straight-line loops are a sliver: v is drawn stretched, and the label says by how much
    assert r"stretched $\times" in shapes.get_ylabel()
    factor = int(shapes.get_ylabel().split(r"$\times")[1].split("$")[0])
    assert shapes.get_aspect() == factor > 1


def test_full_ring_double_layer_square_is_centred_and_framed(square):
    result = square
    ax = plotting.plot_shapes(result).axes[0]
    folded = find_artists(ax, "folded")[0]
    # before: the fold hung at E3 = 1 to 2.4 R0, off its deployed ring
    np.testing.assert_allclose(_drawn_centroid(folded), 0.0, atol=1e-12)
    half = ax.get_xlim()[1]
    extent = max(np.max(np.abs(line.get_xdata())) for line in ax.get_lines()[:2])
    assert extent < half < 1.2 * extent  # framed: the shapes fill the panel
    # the 3D views are centred too
    fig = plotting.plot_snapshots(result, thetas=[math.pi])
    (line,) = find_artists(fig.axes[0], "centreline")
    np.testing.assert_allclose(outline_centroid(np.column_stack(line.get_data_3d())), 0.0, atol=1e-12)


# --- names ---------------------------------------------------------------------------------

def test_models_are_named_from_one_table_in_every_figure(concave, run, models):
    comparison = plot_comparison(models)
    texts = _texts(comparison)
    assert MODEL_LABELS[Model.ROD] in texts and MODEL_LABELS[Model.DER] in texts
    _no_old_names(comparison)
    for make in (study_plots.plot_moment_energy, study_plots.plot_shape_grid, study_plots.plot_packing,
                 study_plots.plot_snapshot_grid):
        fig = make(run)
        texts = " ".join(_texts(fig))
        assert MODEL_LABELS[Model.ROD] in texts
        _no_old_names(fig)
    for make in (plotting.plot_moment, plotting.plot_energy, plotting.plot_shapes, plotting.plot_snapshots):
        _no_old_names(make(concave))


def _sweep(states, packing, loops, curvature=None, sides=None):
    n = len(states)
    coords = {"curvature": ("design", np.asarray(curvature if curvature is not None else np.linspace(-1, 2, n))),
              "sides": ("design", np.asarray(sides if sides is not None else [4] * n)),
              "layers": ("design", np.ones(n, dtype=int)), "model": ("design", np.array(["rod"] * n)),
              "aspect": ("design", np.full(n, 4.0))}
    data = {"state": ("design", np.array(states)), "status": ("design", np.array(["completed"] * n)),
            "packing_ratio": ("design", np.asarray(packing, dtype=float)),
            "peak_moment": ("design", np.linspace(1.3, 2.3, n)), "loops": ("design", np.asarray(loops, dtype=float)),
            "straight_sides": ("design", np.zeros(n, dtype=bool))}
    varied = "curvature" if sides is None else "sides,curvature"
    return xr.Dataset(data, coords=coords, attrs={"varied": varied,
                                                  "settings": '{"R0": 0.2, "thickness": 0.0005}'})


def test_design_map_labels_are_the_shared_mathtext_labels():
    ds = _sweep(["unfoldable"] * 3 + ["foldable"] * 4 + ["inverts"], [0.4, 0.2, 0.2, 0.1, 0.15, 0.2, 0.25, 0.9],
                [3] * 7 + [1])
    fig = design_map(ds, quantities=("packing_ratio", "peak_moment", "loops", "state"))
    ax_p, ax_m, ax_l, ax_s = fig.axes
    assert ax_p.get_xlabel() == LABELS["curvature"]
    assert ax_m.get_ylabel() == LABELS["peak_moment"] and r"\bar M" in ax_m.get_ylabel()
    assert ax_l.get_ylabel() == LABELS["loops"]
    _no_old_names(fig)
    # the title says what the designs share, from the store's settings
    assert fig.get_suptitle() == (r"4-gon rings, $R_0 = 200$ mm, $t \times h = 0.5 \times 2$ mm, "
                                  + MODEL_LABELS[Model.ROD])


# --- curves -----------------------------------------------------------------------------------

def _kinks(x, y, xr, yr) -> np.ndarray:
    """Turning angles (rad) between consecutive drawn segments, in axes-normalized coordinates."""
    p = np.column_stack([(x - xr[0]) / (xr[1] - xr[0]), (y - yr[0]) / (yr[1] - yr[0])])
    d = np.diff(p, axis=0)
    a = np.arctan2(d[:, 1], d[:, 0])
    return np.abs((np.diff(a) + math.pi) % (2 * math.pi) - math.pi)


def test_moment_curve_is_the_hermite_interpolant_without_kinks(concave):
    ax = plotting.plot_moment(concave).axes[0]
    (line,) = find_artists(ax, "moment")
    x, y = line.get_xdata(), line.get_ydata()
    p = concave.path
    # through every path point, exactly
    np.testing.assert_array_equal(x[::PATH_SUBDIVISIONS], p.theta)
    np.testing.assert_array_equal(y[::PATH_SUBDIVISIONS], p.moment_bar)
    xr, yr = ax.get_xlim(), ax.get_ylim()
    old = _kinks(p.theta, p.moment_bar, xr, yr)
    new = _kinks(x, y, xr, yr)
    # the 66-point polyline turns by 1.8 rad (104 deg, in axes-normalized coordinates) at
    # one path point near the minimum of the moment; the densified curve turns by less
    # than 0.25 rad (14 deg) between any two drawn segments (measured: 0.17 rad at the
    # minimum itself, the curvature of the true curve over 1/16 of a path interval)
    assert old.max() > 1.0
    assert new.max() < 0.25
    # the interpolant agrees with the path's own Hermite refinement of the snapping point
    snap = analysis.snapping_point(concave)
    assert np.max(y) == pytest.approx(snap.moment_bar, abs=1e-4)


def test_path_curve_breaks_at_a_jump_and_draws_chords_without_derivatives(concave):
    import dataclasses

    p = concave.path
    s = p.arclength.copy()
    s[10:] -= s[10] - s[9]  # points 9 and 10 at the same arclength: a restarted path
    jumped = dataclasses.replace(concave, path=dataclasses.replace(p, arclength=s))
    x, y = path_curve(jumped, "moment")
    assert np.isnan(x).sum() == 1 and np.isnan(y).sum() == 1
    assert x[np.flatnonzero(np.isnan(x))[0] - 1] == p.theta[9]
    bare = dataclasses.replace(concave, path=dataclasses.replace(p, dmoment_ds=np.full(len(p), np.nan)))
    x, y = path_curve(bare, "moment")
    np.testing.assert_allclose(np.interp(x, p.theta, p.moment_bar), y, atol=1e-12)  # the chords


def test_packing_against_curvature_breaks_at_a_change_of_classification():
    states = ["unfoldable"] * 3 + ["foldable"] * 4 + ["inverts"]
    ds = _sweep(states, [0.4, 0.2, 0.2, 0.1, 0.15, 0.2, 0.25, 0.9], [3] * 7 + [1])
    ax = design_map(ds, quantities=("packing_ratio",)).axes[0]
    (line,) = find_artists(ax, "map-packing_ratio")
    y = np.asarray(line.get_ydata(), dtype=float)
    breaks = np.flatnonzero(np.isnan(y))
    # one NaN at each change (unfoldable -> foldable after design 3, foldable -> inverts after 7)
    np.testing.assert_array_equal(breaks, [3, 8])
    np.testing.assert_array_equal(y[~np.isnan(y)], ds["packing_ratio"].values)


def test_study_packing_line_is_broken_where_the_classification_changes(run):
    import dataclasses

    # label the second case's rod fold as inverting: the line must break between the cases
    first, second = (run.result(lb, Model.ROD) for lb in CASES)
    fake = study_plots._summary(second)
    study_plots._SUMMARIES[id(second)] = dataclasses.replace(fake, state=analysis.FoldState.INVERTS)
    try:
        ax = study_plots.plot_packing(run).axes[0]
        (rod,) = find_artists(ax, "packing-rod")
        assert np.isnan(np.asarray(rod.get_ydata(), dtype=float)).sum() == 1
    finally:
        study_plots._SUMMARIES[id(second)] = fake
    ax = study_plots.plot_packing(run).axes[0]
    (rod,) = find_artists(ax, "packing-rod")
    assert not np.isnan(np.asarray(rod.get_ydata(), dtype=float)).any()  # both foldable: one line


# --- integer axes --------------------------------------------------------------------------------

def test_integer_axes_have_integer_ticks_and_cells_centred_on_them():
    # loops all equal: the old axis ran 2.85 ... 3.15 in steps of 0.05
    ds = _sweep(["foldable"] * 6, np.linspace(0.05, 0.11, 6), [3] * 6)
    ax = design_map(ds, quantities=("loops",)).axes[0]
    ticks = ax.get_yticks()
    assert len(ticks) and np.all(ticks == np.round(ticks))
    assert ax.get_ylim() == pytest.approx((2.5, 3.5))
    # polygons 4, 6, 8 by curvature: cells of unit width centred on 4, 6, 8 (before: 3-5, 5-7, 7-9)
    sides = np.repeat([4, 6, 8], 3)
    curvature = np.tile([-0.5, 0.0, 0.5], 3)
    ds = _sweep(["foldable"] * 9, np.linspace(0.1, 0.2, 9), [3] * 9, curvature=curvature, sides=sides)
    fig = design_map(ds, x="sides", y="curvature", quantities=("packing_ratio", "state"))
    ax = fig.axes[0]
    np.testing.assert_array_equal(ax.get_xticks(), [4, 6, 8])
    assert [t.get_text() for t in ax.get_xticklabels()] == ["4", "6", "8"]
    mesh = find_artists(ax, "map-packing_ratio")[0]
    edges = np.unique(mesh.get_coordinates()[..., 0])
    np.testing.assert_allclose(edges, np.arange(3.5, 9.0, 1.0))
    z = np.ma.getdata(mesh.get_array()).reshape(3, 5)
    assert np.isnan(z[:, [1, 3]]).all() and np.isfinite(z[:, [0, 2, 4]]).all()  # n = 5, 7 were not run


# --- titles -----------------------------------------------------------------------------------------

def test_titles_name_the_design_with_the_values_run(clamped):
    title = design_title(clamped)
    assert title == (r"6-gon ring, $c = -2.0944$, $R_0 = 200$ mm, $t \times h = 0.5 \times 2$ mm, "
                     + MODEL_LABELS[Model.ROD])
    for make in (plotting.plot_moment, plotting.plot_energy, plotting.plot_shapes, plotting.plot_snapshots):
        assert make(clamped).get_suptitle().replace("\n", " ") == title.replace(",\n", ", ")
    assert format_values([-2.0943951, -2.1, -1.8, 0.0, 3.0000000000000004]) == ["-2.0944", "-2.1", "-1.8", "0", "3"]
    # values that read alike at 4 decimals get more digits
    assert format_values([1.00001, 1.00002]) == ["1.00001", "1.00002"]


def test_study_panels_are_named_by_the_curvature_run(tmp_path):
    from ringfold.studies.catalog import builtin_study
    from ringfold.studies.study import JobOutcome, JobSource, StudyRun

    study = builtin_study("hexagon").reduced(["c = -2.1"], models=(Model.ROD,))
    job = study.jobs()[0]
    result = job.run()
    run = StudyRun(study, (JobOutcome(job, JobSource.COMPUTED, result, 0.0, tmp_path / "x"),), 0.0)
    grid = study_plots.plot_shape_grid(run)
    assert grid.axes[0].get_title() == "$c = -2.0944$"
    assert "c = -2.1" not in " ".join(_texts(grid))


# --- snapshots ------------------------------------------------------------------------------------

def test_loading_point_names_never_overlap(concave, run, square):
    for result in (concave, square):
        fig = plotting.plot_snapshots(result, thetas=np.linspace(0, math.pi, 9))
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        canvas = FigureCanvasAgg(fig)
        canvas.draw()
        renderer = canvas.get_renderer()
        for ax in fig.axes:
            a, b = find_artists(ax, "loading-labels")
            assert (a.get_text(), b.get_text()) == ("A", "B")
            assert not a.get_window_extent(renderer).overlaps(b.get_window_extent(renderer)), ax.get_title()
    # a study's snapshots carry a scale bar in R0 instead of tick labels
    fig = study_plots.plot_snapshot_grid(run)
    for sub in fig.subfigs[1:]:
        for ax in sub.axes:
            bar, text = find_artists(ax, "scale-bar")
            x, y, z = bar.get_data_3d()
            length = float(np.hypot(np.ptp(x), np.ptp(y)))
            assert text.get_text() == rf"${length:g}\,R_0$"


# --- comparison ---------------------------------------------------------------------------------------

def test_comparison_has_a_difference_panel_on_one_theta_grid(models):
    concave, der = models["rod"], models["der"]
    fig = plot_comparison(models)
    diff_axes = [ax for ax in fig.axes if find_artists(ax, "moment-difference")]
    (ax,) = diff_axes
    (line,) = find_artists(ax, "moment-difference")
    theta, delta = line.get_xdata(), line.get_ydata()
    assert np.all(np.diff(theta) > 0) and theta[0] == 0.0
    # at a path point of the full-ring model, the difference is its moment minus the rod's interpolant
    k = len(der.path) // 2
    i = int(np.argmin(np.abs(theta - der.path.theta[k])))
    rod_at = np.interp(theta[i], *path_curve(concave, "moment"))
    der_at = np.interp(theta[i], *path_curve(der, "moment"))
    assert delta[i] == pytest.approx(der_at - rod_at, abs=1e-12)
    # the models agree to ~1e-3 of the peak (test_der): the panel resolves what the overlay hides
    assert 1e-5 < np.nanmax(np.abs(delta)) < 0.02
    assert ax.get_ylabel().startswith(LABELS["moment_difference"])
    assert find_artists([a for a in fig.axes if find_artists(a, "energy-difference")][0], "energy-difference")


# --- animation ----------------------------------------------------------------------------------------

def test_animation_is_at_least_1000_pixels_wide(concave, tmp_path):
    from PIL import Image

    path = study_plots.animate_fold(concave, tmp_path / "fold.gif", frames=3, title="Concave hexagon")
    with Image.open(path) as im:
        assert im.size[0] >= 1000 and im.n_frames == 3
