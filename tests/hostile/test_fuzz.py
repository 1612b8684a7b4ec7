"""Property-based fuzzing: any input ends in a result or a clear error, never a traceback.

Hypothesis draws values for the main API entry points (specifications, ring files, study
files, sweep spaces) and for the commands' options, from strategies that mix sensible
values with the ones that broke things: NaN, infinities, huge and tiny numbers, zero,
negative counts, wrong types, empty and very long strings. A "clear error" is a
:class:`ValueError` or :class:`TypeError` (for the API) or exit status 2 (for the command
line) with a short message; every case runs under a time bound and the counts are
tallied (see the suite's summary line). Seeded (``derandomize``), so a run is reproducible.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ringfold import (CircleRing, ContinuationSettings, DEROptions, FEOptions, Loading, Material, PolygonRing,
                      RodOptions, Section, SizeConvention, admissible_curvature_range, summarize)
from ringfold.ring_file import ring_from_dict
from ringfold.studies import StudySpecError, study_from_dict
from ringfold.sweep import space_from_dict

from .cases import run_cli
from .tally import Hang, tally, time_bound

FUZZ = settings(max_examples=150, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])

#: Numbers that broke things before, and ordinary ones.
NASTY_FLOATS = st.one_of(st.sampled_from([0.0, -0.0, 1.0, -1.0, 1e-300, 1e308, -1e308, math.nan, math.inf, -math.inf,
                                          2e-15, 0.5, 200.0, 1e-9, 1e6]),
                         st.floats(allow_nan=True, allow_infinity=True))
NASTY_INTS = st.one_of(st.sampled_from([0, 1, 2, 3, 4, 5, 6, 8, 12, -1, 10**12, 2**63]), st.integers())
ANYTHING = st.one_of(NASTY_FLOATS, NASTY_INTS, st.booleans(), st.none(), st.text(max_size=20),
                     st.lists(st.integers(), max_size=3), st.dictionaries(st.text(max_size=5), st.integers(), max_size=2))
JSON = st.recursive(st.one_of(st.none(), st.booleans(), NASTY_FLOATS, NASTY_INTS, st.text(max_size=12)),
                    lambda children: st.one_of(st.lists(children, max_size=4),
                                               st.dictionaries(st.text(max_size=8), children, max_size=4)),
                    max_leaves=25)


def _api(call):
    """Run ``call``; a result or a clear error is fine, anything else fails the test."""
    try:
        with time_bound(30):
            value = call()
    except Hang:
        tally("api", "hang")
        raise
    except (ValueError, TypeError) as exc:
        message = str(exc)
        assert message and len(message) < 2000, f"unclear error {type(exc).__name__}: {message[:200]!r}"
        tally("api", "clear error")
        return None
    except Exception as exc:  # noqa: BLE001 - the point of the test
        tally("api", "traceback")
        raise AssertionError(f"{type(exc).__name__} escaped: {exc}") from exc
    tally("api", "result")
    return value


@FUZZ
@given(sides=ANYTHING, curvature=ANYTHING, R0=ANYTHING, rc=ANYTHING, size=st.one_of(st.sampled_from(
    ["source", "length", "circumradius", "x", 3]), ANYTHING))
def test_polygon_rings(sides, curvature, R0, rc, size):
    ring = _api(lambda: PolygonRing(sides, curvature, R0, rc, size))
    if ring is not None:
        assert math.isfinite(ring.length) and ring.length > 0 and math.isfinite(ring.area)


@FUZZ
@given(R0=ANYTHING, layers=ANYTHING, offset=ANYTHING)
def test_circle_rings(R0, layers, offset):
    _api(lambda: CircleRing(R0, layers, offset))


@FUZZ
@given(t=ANYTHING, h=ANYTHING, E=ANYTHING, nu=ANYTHING, theta=ANYTHING)
def test_sections_materials_loadings(t, h, E, nu, theta):
    _api(lambda: Section(t, h))
    _api(lambda: Material(E, nu))
    _api(lambda: Loading(theta))


@FUZZ
@given(a=ANYTHING, b=ANYTHING, c=ANYTHING)
def test_options(a, b, c):
    _api(lambda: RodOptions(a, b, c))
    _api(lambda: DEROptions(nodes=a, max_edge_turning=b, perturbation=c))
    _api(lambda: FEOptions(element_size=a, corner_elements=b, increments=c))
    _api(lambda: ContinuationSettings(initial_step=a, min_step=b, max_steps=c))


@FUZZ
@given(data=JSON)
def test_ring_files_of_any_shape(data):
    _api(lambda: ring_from_dict(data))


@FUZZ
@given(pieces=st.lists(st.one_of(
    st.fixed_dictionaries({"arc": st.fixed_dictionaries({"radius": NASTY_FLOATS, "angle": NASTY_FLOATS})}),
    st.fixed_dictionaries({"line": st.fixed_dictionaries({"length": NASTY_FLOATS})})), min_size=1, max_size=6),
    loading=st.one_of(st.none(), st.lists(st.fixed_dictionaries({"at": NASTY_FLOATS, "sense": ANYTHING}), max_size=3)),
    symmetric=ANYTHING)
def test_ring_files_of_the_right_shape(pieces, loading, symmetric):
    data = {"pieces": pieces, "symmetric": symmetric}
    if loading is not None:
        data["loading"] = loading
    _api(lambda: ring_from_dict(data))


@FUZZ
@given(data=JSON)
def test_study_files_of_any_shape(data):
    try:
        _api(lambda: study_from_dict(data))
    except StudySpecError:  # pragma: no cover - a ValueError, counted above
        pass


@FUZZ
@given(entry=st.dictionaries(st.sampled_from(["polygon", "curvatures", "curvature", "layers", "size", "R0",
                                              "corner_radius", "circle", "eight", "label", "layer_offset",
                                              "waist_ratio", "models"]), ANYTHING, max_size=6),
       top=st.dictionaries(st.sampled_from(["name", "title", "models", "nodes_per_layer", "theta_end",
                                            "clamp_curvatures", "notes"]), ANYTHING, max_size=4))
def test_study_files_of_the_right_shape(entry, top):
    _api(lambda: study_from_dict({**top, "rings": [entry]}))


@FUZZ
@given(data=JSON)
def test_sweep_spaces_of_any_shape(data):
    space = _api(lambda: space_from_dict(data))
    if space is not None:
        _api(lambda: space[0].size)


@FUZZ
@given(axis=st.sampled_from(["sides", "layers", "curvature", "corner_ratio", "aspect", "nu", "model"]),
       spec=st.one_of(st.fixed_dictionaries({"linspace": st.lists(ANYTHING, max_size=4)}),
                      st.fixed_dictionaries({"admissible": ANYTHING}), st.lists(ANYTHING, max_size=4), ANYTHING))
def test_sweep_axes(axis, spec):
    result = _api(lambda: space_from_dict({"grid": {axis: spec}}))
    if result is not None:
        space, settings_ = result
        _api(lambda: space.designs(settings_)[:3])


@settings(max_examples=40, deadline=None, derandomize=True, database=None)
@given(sides=st.sampled_from([4, 6, 8, 10]), fraction=st.floats(0.0, 1.0), rc=st.sampled_from([2e-3, 5e-3, 1e-2]),
       aspect=st.sampled_from([1.0, 2.0, 4.0, 8.0, 50.0]), nu=st.floats(-0.9, 0.49))
def test_folds_of_admissible_rings_report_only_what_their_path_supports(sides, fraction, rc, aspect, nu):
    """Real folds (the rod model, about 0.05 s each) over the admissible designs."""
    from ringfold import analysis, fold

    low, high = admissible_curvature_range(sides, SizeConvention.SOURCE)
    ring = PolygonRing(sides, low + fraction * (high - low), corner_radius=rc)
    result = _api(lambda: fold(ring, Section(0.5e-3, aspect * 0.5e-3), Material(200e9, nu)))
    if result is None:
        return
    s = summarize(result)
    reached = result.status.ok and abs(result.path.theta[-1] - math.pi) < 1e-9
    flat = reached and analysis.folded_shape(result).planarity <= analysis.PLANAR_TOLERANCE
    for name in ("self_intersecting", "energy_at_pi"):
        assert (getattr(s, name) is None) == (not reached), name
    for name in ("loops", "packing_ratio", "straight_sides"):
        assert (getattr(s, name) is None) == (not flat), name
    for name in ("loops", "packing_ratio", "straight_sides", "self_intersecting", "energy_at_pi", "peak_moment"):
        if getattr(s, name) is None:
            assert s.null_reasons[name], name
    if s.packing_ratio is not None:
        assert 0.0 < s.packing_ratio < 1.5
    if s.peak_moment is not None:
        assert math.isfinite(s.peak_moment) and 0.0 < s.theta_at_peak < math.pi


# --- the command line -----------------------------------------------------------------

OPTION_VALUES = st.sampled_from(["0", "-1", "1", "3", "6", "1e308", "-1e308", "1e-300", "nan", "inf", "-inf", "abc",
                                 "", "2e-15", "0.5", "200", "12.9", "1e12", "-0", "source", "der", "rod", "fe"])
FOLD_OPTIONS = st.sampled_from(["--polygon", "--curvature", "--R0", "--corner-radius", "--thickness", "--height",
                                "--E", "--nu", "--size", "--layers", "--model", "--nodes", "--perturbation"])


@settings(max_examples=120, deadline=None, derandomize=True, database=None)
@given(options=st.lists(st.tuples(FOLD_OPTIONS, OPTION_VALUES), max_size=4))
def test_fold_command_options(tmp_path_factory, options):
    args = ["fold", "--json", "--no-figures", "--quiet", "--out", str(tmp_path_factory.mktemp("fold"))]
    for flag, value in options:
        args += [flag, value]
    code, output, outcome = run_cli(args, seconds=120)
    assert outcome != "traceback", f"{args}: {output[-2000:]}"
    assert code in (0, 1, 2), output
    if code == 2:
        assert "Error:" in output


@settings(max_examples=60, deadline=None, derandomize=True, database=None)
@given(axis=st.sampled_from(["--polygon", "--layers", "--curvature", "--corner-ratio", "--aspect", "--nu", "--model"]),
       value=st.sampled_from(["admissible:3", "admissible:0", "admissible:abc", "admissible:1e12", "-1:1:2", "1:2",
                              "a:b:c", "6", "4,6", "rod,der", "fe", "nan", "", ",", "1e308", "-2.5", "0:0:0",
                              "1:2:1000000000000"]))
def test_sweep_command_axes(tmp_path_factory, axis, value):
    out = tmp_path_factory.mktemp("sweep") / "s.nc"
    code, output, outcome = run_cli(["sweep", axis, value, "--serial", "--json", "--no-map", "--out", str(out)],
                                    seconds=120)
    assert outcome != "traceback", output[-2000:]
    assert code in (0, 2), output


@pytest.mark.parametrize("args", [["--help"], ["fold", "--help"], ["sweep", "--help"], ["nonsense"],
                                  ["fold", "--no-such-option"], ["fold", "--polygon"]])
def test_help_and_unknown_commands(args):
    code, output, outcome = run_cli(args)
    assert outcome != "traceback" and code in (0, 2)
