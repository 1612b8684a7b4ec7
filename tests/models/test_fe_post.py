"""Reading CalculiX output and turning it into a fold, without running CalculiX.

Synthetic ``.dat``/``.frd``/``.sta`` files in ccx's formats (ASCII and binary) and the rod
model's configurations stand in for solver output, so these tests are fast.
"""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest

from ringfold import PolygonRing, fold
from ringfold.fe.run import read_dat_totals, read_frd_displacements, read_sta_iterations
from ringfold.fe.solve import _derivative, _half_to_full, curvatures_from_frames


def _frd_header(count: int, fmt: int) -> bytes:
    lines = ["    1C", "    1UUSER", f"    2C{'':18s}{count:12d}{'':37s}{fmt:1d}"]
    return ("\n".join(lines) + "\n").encode()


def _result_header(time: float, count: int, fmt: int) -> bytes:
    lines = ["    1PSTEP                         1           1           1",
             f"  100CL  101{time:12.5E}{count:12d}                     1    1           {fmt}",
             " -4  DISP        4    1", " -5  D1          1    2    1    0", " -5  D2          1    2    2    0",
             " -5  D3          1    2    3    0", " -5  ALL         1    2    0    0    1ALL"]
    return ("\n".join(lines) + "\n").encode()


@pytest.fixture
def nodes():
    rng = np.random.default_rng(7)
    ids = np.array([6, 7, 9, 12])
    X = rng.uniform(-200, 200, (4, 3))
    U = [rng.uniform(-500, 500, (4, 3)) for _ in range(2)]
    return ids, X, U


def test_read_ascii_frd(tmp_path, nodes):
    ids, X, U = nodes
    out = _frd_header(len(ids), 1)
    out += b"".join(f" -1{i:10d}{x[0]:12.5E}{x[1]:12.5E}{x[2]:12.5E}\n".encode() for i, x in zip(ids, X)) + b" -3\n"
    out += b"    3C                             1                                     1\n"
    out += b" -1         1    4    0    1\n -2         6         7         9        12\n -3\n"
    for t, u in zip((0.5, 1.0), U):
        out += _result_header(t, len(ids), 1)
        out += b"".join(f" -1{i:10d}{v[0]:12.5E}{v[1]:12.5E}{v[2]:12.5E}\n".encode() for i, v in zip(ids, u)) + b" -3\n"
    out += b" 9999\n"
    path = tmp_path / "a.frd"
    path.write_bytes(out)
    got_ids, got_X, times, disp = read_frd_displacements(path)
    assert np.array_equal(got_ids, ids) and np.array_equal(times, [0.5, 1.0])
    # ASCII: six significant digits
    assert np.allclose(got_X, X, rtol=1e-5, atol=0) and np.allclose(disp, U, rtol=1e-5, atol=0)


def test_read_binary_frd(tmp_path, nodes):
    ids, X, U = nodes
    out = _frd_header(len(ids), 3)
    out += b"".join(struct.pack("<i3d", int(i), *x) for i, x in zip(ids, X))
    # one 20-node brick (type 4): four header integers and twenty node numbers
    out += b"    3C                             1                                     2\n"
    out += struct.pack("<4i", 1, 4, 0, 1) + struct.pack("<20i", *range(1, 21))
    for t, u in zip((0.5, 1.0), U):
        out += _result_header(t, len(ids), 2)
        out += b"".join(struct.pack("<i3f", int(i), *v) for i, v in zip(ids, u))
    out += b" 9999\n"
    path = tmp_path / "b.frd"
    path.write_bytes(out)
    got_ids, got_X, times, disp = read_frd_displacements(path)
    assert np.array_equal(got_ids, ids) and np.array_equal(times, [0.5, 1.0])
    assert np.array_equal(got_X, X)                                     # doubles: exact
    assert np.allclose(disp, U, rtol=1e-7, atol=0)                      # floats: 7 digits


def test_read_truncated_files_keeps_the_complete_blocks(tmp_path, nodes):
    # a run stopped by its timeout leaves files cut in the middle of a record
    ids, X, U = nodes
    out = _frd_header(len(ids), 3) + b"".join(struct.pack("<i3d", int(i), *x) for i, x in zip(ids, X))
    for t, u in zip((0.5, 1.0), U):
        out += _result_header(t, len(ids), 2) + b"".join(struct.pack("<i3f", int(i), *v) for i, v in zip(ids, u))
    path = tmp_path / "cut.frd"
    path.write_bytes(out[:-10])
    _, _, times, disp = read_frd_displacements(path)
    assert np.array_equal(times, [0.5]) and np.allclose(disp[0], U[0], rtol=1e-7)
    dat = tmp_path / "cut.dat"
    dat.write_text("\n total internal energy for set ERING and time  0.1000000E+00\n\n        2.155006E+01\n"
                   "\n total internal energy for set ERING and time  0.2000000E+00\n")
    assert np.array_equal(read_dat_totals(dat)[("internal", "ERING")][0], [0.1])


def test_read_dat_and_sta(tmp_path):
    dat = tmp_path / "r.dat"
    dat.write_text("\n total internal energy for set ERING and time  0.1000000E+00\n\n        2.155006E+01\n"
                   "\n total kinetic energy for set ERING and time  0.1000000E+00\n\n        1.583224E-08\n"
                   "\n total internal energy for set ERING and time  0.2000000E+00\n\n        8.647601E+01\n")
    totals = read_dat_totals(dat)
    assert np.array_equal(totals[("internal", "ERING")][0], [0.1, 0.2])
    assert np.array_equal(totals[("internal", "ERING")][1], [21.55006, 86.47601])
    assert np.array_equal(totals[("kinetic", "ERING")][1], [1.583224e-08])
    sta = tmp_path / "r.sta"
    sta.write_text("SUMMARY OF JOB INFORMATION\n  STEP      INC     ATT  ITRS     TOT TIME     STEP TIME      INC TIME\n"
                   "     1          1     1     5  0.100000E+00  0.100000E+00  0.100000E+00\n"
                   "     1          2     1U    6  0.100000E+00  0.100000E+00  0.150000E+00\n"
                   "     1          2     2     4  0.137500E+00  0.137500E+00  0.375000E-01\n")
    t, its = read_sta_iterations(sta)
    # the cut-back attempt of increment 2 is replaced by the converged one
    assert np.array_equal(t, [0.1, 0.1375]) and np.array_equal(its, [5, 4])


def test_derivative_uses_the_mirror_symmetry_at_the_ends():
    # U even about 0 and pi (SPEC: mirror E1 -> -E1): the difference is exact for this U
    u = np.linspace(0.0, 1.0, 61)
    theta = math.pi * (u + 0.05 * np.sin(2 * math.pi * u))  # non-uniform, 0.04 to 0.06 rad apart
    U = 1 - np.cos(2 * theta)
    dU = _derivative(U, theta, start=1, end=1)
    assert dU[0] == 0.0 and dU[-1] == 0.0
    assert np.allclose(dU, 2 * np.sin(2 * theta), atol=0.01)  # second order: h^2 |U'''| / 6 ~ 0.005
    M = 0.25 * dU
    dM = _derivative(M, theta, start=-1, end=-1)
    assert np.allclose(dM, np.cos(2 * theta), atol=0.02)  # a second difference: twice the error
    # without the symmetry: second-order one-sided ends
    assert _derivative(U, theta)[0] != 0.0


def test_curvatures_from_frames_reproduce_the_rod_model():
    result = fold(PolygonRing(6, 0.0))
    k = curvatures_from_frames(result.frames, result.node_s, result.ring.length) * result.ring.R0
    # away from the joints (where k1 jumps and the two-interval mean sits half way) the
    # second-order rotation difference matches the rod's own curvatures; on the rod mesh
    # (spacing R0/20 on the sides) the error is O(h^2 k'') ~ 1e-3
    interior = result.nodes_of_kind(result.ring.segments[1].kind)
    assert np.max(np.abs(k[:, interior] - result.curvature_bar[:, interior])) < 2e-2


def test_half_to_full_mirror():
    result = fold(PolygonRing(6, -1.8))
    L = result.ring.length
    half = result.node_s >= 0.5 * L - 1e-12
    s_half = np.append(result.node_s[half], L)
    pts = np.concatenate([result.points[:, half], result.points[:, :1]], axis=1)
    frs = np.concatenate([result.frames[:, half], result.frames[:, :1]], axis=1)
    s, P, F = _half_to_full(pts, frs, s_half, L)
    # the rod model's ring is mirror symmetric to its solver tolerance (1e-10)
    assert np.allclose(s, result.node_s, atol=1e-12)
    assert np.allclose(P, result.points, atol=1e-9 * result.ring.R0)
    assert np.allclose(F, result.frames, atol=1e-9)
