"""Self-contact of the full-ring discrete rod: a smooth barrier between non-neighbouring edges.

Contract
--------
Given the nodes ``X`` (N, 3) and edge quaternions ``Q`` (N, 4) of the discrete ring of
:mod:`ringfold.der._kernels` (normalized with ``R0``; energies in units of ``GJ / R0``),
:class:`SelfContact` finds the candidate edge pairs with a KD-tree, and
:func:`contact_assemble` adds to the ring's gradient and sparse Hessian the exact first
and second derivatives of a contact energy ``E_c(X, Q)`` that is zero while every pair of
non-neighbouring strands is apart by more than ``(1 + width)`` times its contact distance,
and grows without bound as a pair closes to it. ``E_c`` is C2 in the unknowns, so Newton
keeps its exact Hessian and the continuation keeps its tangents. The module also measures
the true gaps of a configuration (:meth:`SelfContact.gaps`) and checks that a straight-line
motion between two configurations does not make strands pass through each other
(:meth:`SelfContact.crosses`).

Contact distance (SPEC 8)
-------------------------
A strip is ``t`` thick in the ring's plane (along ``e2``) and ``h`` tall out of it (along
``e1``). Two aligned strips touch when their centrelines' separation ``Delta`` reaches the
boundary of the Minkowski sum of their sections, a rectangle of half-sides ``h`` (along
``e1``) and ``t`` (across it). Its gauge (the norm whose unit ball it is), rounded to a
superellipse of exponent 4 so that it is smooth,

    rho_X(Delta) = ((Delta . e1_X / h)^4 + ((|Delta|^2 - (Delta . e1_X)^2) / t^2)^2)^(1/4),

is 1 on contact; for two strands with different frames, ``1 + gamma`` is the harmonic mean
of ``rho_A`` and ``rho_B`` (the contact distance along ``n`` is the mean of the two
strands' radial distances), and the relative gap of a pair is
``gamma = 2 rho_A rho_B / (f (rho_A + rho_B)) - 1`` (``f`` below). This reproduces the
distances of SPEC 8 exactly (side by side in the plane ``t``, stacked ``h``), gives
``(h + t) / 2`` for a strip lying across one standing on edge and ``sqrt(2) t`` at 45
degrees between ``e1`` and ``e2`` (exact for the rectangle). It errs at the rectangle's
corners: in the corner direction ``atan(t / h)`` the rounded gauge lets the strands
approach to ``2^(-1/4) = 0.84`` of the true distance. The exponent 4 matters: the gauge of
an ellipse (exponent 2) makes a pair stacked along ``e1`` touch at a pointed tip, so a
pressed stack would want to roll off sideways (a spurious negative eigenvalue, seen on the
double-layer square); with exponent 4 a lateral offset changes the gap only at fourth
order, like the flat faces of the real strips. A capsule (one distance for both
directions, :class:`~ringfold.der.options.ContactOptions`) uses exponent 2: a circle.

Energy
------
Per candidate pair of edges ``(j, k)`` (end points ``P0 = x_j, P1 = x_{j+1}``,
``P2 = x_k, P3 = x_{k+1}``, frames ``q_j, q_k``: 20 unknowns) seven primitives, each a
weight times the barrier ``Phi(gamma)``:

- edge-edge: the closest points of the two edges' *lines*, ``x(s) = P0 + s a``,
  ``y(r) = P2 + r b`` with ``s = (C Wa - B Wb) / (A C - B^2)``,
  ``r = (B Wa - A Wb) / (A C - B^2)`` (``A = a.a, B = a.b, C = b.b, Wa = w.a, Wb = w.b``,
  ``w = P2 - P0``), squared distance ``|Delta|^2 = w.w + r Wb - s Wa`` and
  ``Delta . e = w.e + r b.e - s a.e``; weight ``m(sin^2 phi) chi(s) chi(r)``;
- point-line, for each end point and the midpoint of one edge against the other edge's
  line (``p`` relative to the line's start, direction ``v``): ``rho = p.v / v.v``,
  ``|Delta|^2 = p.p - (p.v)^2 / v.v``, ``Delta . e = p.e - rho v.e``; weight
  ``chi(rho) / 2`` for a node (every node belongs to two edges) and ``chi(rho)`` for a
  midpoint.

``chi`` is a window in the line parameter: 1 between the nodes, 0 beyond a transition
of half-length ``delta_i = l_min,i / 4`` round every node ``i`` (``l_min,i`` the shorter
of its two edges; for the edge-edge primitive at most ``t / 2``, since two crossing lines
may meet on an extension while the strands, turned at the node, do not), with the C2
quintic smooth step ``S(x) = 10 x^3 - 15 x^4 + 6 x^5`` on the transitions. Because
``S(x) + S(1 - x) = 1`` and both edges of a node use the same ``delta_i``, the windows of
consecutive collinear edges add up to one: a contact point sliding along a straight
strand feels one barrier, not one per edge. ``m`` (the same
smooth step in ``sin^2 phi``, from 0 at ``phi_0`` to 1 at ``2 phi_0``, ``phi`` the angle
between the edges, ``phi_0`` twice the mesh's largest turning per edge, at most 0.35)
keeps the edge-edge primitive to clearly crossing edges: for shallower angles the
closest point of two lines slides along them by the kink of the polyline over ``phi``,
and its window terms would dominate the Hessian. Shallower crossings are caught by the
point-line primitives, whose samples are half an edge apart: two strands crossing at
``phi`` cannot come closer than ``sqrt(D^2 - (l sin(phi) / 4)^2)`` (about ``0.9 h`` for
stacked strands at ``2 phi_0``, the worst case, at 240 nodes per hexagon).

The barrier on ``x = gamma / width`` is the IPC barrier (Li et al., *Incremental
Potential Contact*, 2020, eq. 6) ``b(x) = -(x - 1)^2 ln x`` for ``x_lo <= x < 1``, 0 for
``x >= 1`` (``b, b', b''`` all vanish at ``x = 1``: C2), and below ``x_lo = 0.001`` its
second-order Taylor polynomial at ``x_lo`` (convex, finite for every ``x > -1 / width``,
so a Newton iterate that overshoots into a strand is pushed back instead of failing).
``Phi = kappa b(x)`` with ``kappa = F_c width t``: for small gaps the pair pushes with
``~ kappa / gap = F_c t width / gap`` (``F_c`` the option ``force_scale``, in ``GJ / R0^2``;
exactly ``F_c`` times ``-b'(x)``, 1.19 at half the width, for one in-plane primitive), so
that a converged state stays out of the extension while a pair carries less than about
``F_c / x_lo = 1000 F_c``.

All primitives are functions of 12 dot products ``z`` of ``a, b, w, e1_A, e1_B`` (the
gauge needs only ``Delta . e1`` and ``|Delta|^2``); the
code differentiates each primitive in those scalars (forward-mode second-order jets, exact
to round-off) and maps to the 20 unknowns with the chain rule
``H = G^T E_zz G + sum_i E_z,i d^2 z_i``, where ``G = dz/du`` and the constant-structure
``d^2 z_i`` come from the bilinear dot products and the quadratic ``e1(q)``.

Deployed pairs. A pair closer than ``(1 + width)`` times its contact distance in the
stress-free deployed shape (the layers of a coiled ring, which
:class:`~ringfold.geometry.CoiledPolygonRing` offsets by
``layer_offset (1 - cos(2 pi s / L)) / 2``: less than ``h`` apart almost everywhere, and
passing through each other at the corner opposite the loading corner) gets the factor
``f = (1 + gamma_0) / (1 + width) < 1`` on its contact distance (``gamma_0`` the smaller
of its primitives' and its segments' deployed gaps), so that the deployed ring stays
stress-free; every pair within a cell of :data:`FACTOR_SPREAD` (0.05 R0, at least the
longest edge) of arc length on both strands of such a pair takes the smallest factor
around it, since neighbouring pairs share nodes and the layers slide along each other; a
pair whose factor falls below 0.25 (where the deployed layers pass through each other) is
left out, and with it the rim of that zone.

What it does not do
-------------------
No friction (the strands slide freely), no contact between neighbouring edges (pairs
less than ``2 (1 + width) D_max`` apart along the ring, or fewer than three edges apart,
are never candidates: a strand cannot fold back on itself that tightly without a hairpin
of radius below its height), no exact rectangle (see above), and no contact of a loading
point with a rigid tool. The window extends each edge's line by ``delta_i`` beyond its
nodes, so where the strand turns by ``psi`` at a node the contact acts up to
``delta_i psi`` early (about 0.1 ``t`` at 240 nodes per hexagon, folded), and the blend of
two lines of different direction at a node leaves a slight corrugation of the energy along
a sliding contact (stiffness of order ``F psi / delta_i``). The barrier keeps the gaps of
a converged state positive; :meth:`SelfContact.crosses` is what keeps a Newton iterate
from tunnelling through a strand in one update.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numba.extending import register_jitable
from scipy.spatial import cKDTree

from ._kernels import BLOCK, _scatter

__all__ = ["BARRIER_LOW", "DEPLOYED_FACTOR_MIN", "WINDOW", "ContactGeometry", "SelfContact", "barrier",
           "contact_assemble", "pair_gaps", "segment_closest_points"]

#: Half-length of the window transitions round every node, in units of the shorter of
#: its two edges.
WINDOW = 0.25
#: Half-length of the edge-edge windows' transitions, at most, in units of the in-plane
#: contact distance.
EDGE_WINDOW = 0.5
#: Edge-edge primitives act on edges crossing at more than ``2 x`` the mesh's largest
#: turning per edge (their closest points are then not thrown about by the polyline's
#: kinks), at most at this angle (rad); fully from twice that.
CROSSING_ANGLE_MAX = 0.35
#: Where the log barrier hands over to its quadratic Taylor extension (in units of the width).
BARRIER_LOW = 1e-3
#: Deployed pairs whose contact distance would have to shrink below this factor are left out.
DEPLOYED_FACTOR_MIN = 0.25
#: Arc length (in R0, along both strands) over which a deployed pair's factor ``f`` is
#: shared with its neighbours (at least the longest edge).
FACTOR_SPREAD = 0.05

#: Margin of the Verlet lists of candidate pairs, in units of the search radius: pairs
#: within ``(1 + VERLET_SKIN)`` times it are kept and searched again only after some
#: midpoint has moved by half that margin.
VERLET_SKIN = 1.0
#: Conservative-advancement iterations of :func:`closing_fraction` before it samples the
#: rest of a slow pair's motion at this many points.
ADVANCE_ITERATIONS = 16
ADVANCE_SAMPLES = 16
#: A pair inside the barrier may close to this fraction of its true gap in one update
#: (:func:`closing_fraction`).
CLOSING = 0.5
#: Centrelines closer than this fraction of the in-plane contact distance count as crossing.
CROSSING_FRACTION = 0.05

# parameter vector of the kernels
_IH, _IT, _POW, _WIDTH, _KAPPA, _XLO, _C0, _C1, _PMIN = range(9)
_NPRM = 9

# the 12 dot products z: A = a.a, B = a.b, C = b.b, Wa = w.a, Wb = w.b, W = w.w,
# aA = a.eA, bA = b.eA, wA = w.eA, aB = a.eB, bB = b.eB, wB = w.eB
_A, _B, _C, _WA, _WB, _W, _AA, _BA, _WAE, _AB, _BB, _WBE = range(12)
_NZ = 12
_NDOF = 20
# vector operands of each z: 0 = a, 1 = b, 2 = w, 3 = eA, 4 = eB
_ZU = np.array([0, 0, 1, 2, 2, 2, 0, 1, 2, 0, 1, 2], dtype=np.int64)
_ZV = np.array([0, 1, 1, 0, 1, 2, 3, 3, 3, 4, 4, 4], dtype=np.int64)
# coefficients of a, b, w on the end points P0..P3
_VC = np.array([[-1.0, 1.0, 0.0, 0.0], [0.0, 0.0, -1.0, 1.0], [-1.0, 0.0, 1.0, 0.0]])


def _point_line_maps() -> np.ndarray:
    """``y = L z`` for the six point-line primitives (the end points and midpoints of each
    edge against the other edge's line): y = (p.p, p.v, v.v, p.eA, v.eA, p.eB, v.eB)."""
    L = np.zeros((6, 7, _NZ))
    # P0 against the line of edge k: p = P0 - P2 = -w, v = b
    L[0, 0, _W] = 1; L[0, 1, _WB] = -1; L[0, 2, _C] = 1
    L[0, 3, _WAE] = -1; L[0, 4, _BA] = 1; L[0, 5, _WBE] = -1; L[0, 6, _BB] = 1
    # P1 against the line of edge k: p = P1 - P2 = a - w, v = b
    L[1, 0, _A] = 1; L[1, 0, _WA] = -2; L[1, 0, _W] = 1; L[1, 1, _B] = 1; L[1, 1, _WB] = -1; L[1, 2, _C] = 1
    L[1, 3, _AA] = 1; L[1, 3, _WAE] = -1; L[1, 4, _BA] = 1; L[1, 5, _AB] = 1; L[1, 5, _WBE] = -1; L[1, 6, _BB] = 1
    # P2 against the line of edge j: p = P2 - P0 = w, v = a
    L[2, 0, _W] = 1; L[2, 1, _WA] = 1; L[2, 2, _A] = 1
    L[2, 3, _WAE] = 1; L[2, 4, _AA] = 1; L[2, 5, _WBE] = 1; L[2, 6, _AB] = 1
    # P3 against the line of edge j: p = P3 - P0 = w + b, v = a
    L[3, 0, _W] = 1; L[3, 0, _WB] = 2; L[3, 0, _C] = 1; L[3, 1, _WA] = 1; L[3, 1, _B] = 1; L[3, 2, _A] = 1
    L[3, 3, _WAE] = 1; L[3, 3, _BA] = 1; L[3, 4, _AA] = 1; L[3, 5, _WBE] = 1; L[3, 5, _BB] = 1; L[3, 6, _AB] = 1
    # midpoint of edge j against the line of edge k: p = a / 2 - w, v = b
    L[4, 0, _A] = 0.25; L[4, 0, _WA] = -1; L[4, 0, _W] = 1; L[4, 1, _B] = 0.5; L[4, 1, _WB] = -1; L[4, 2, _C] = 1
    L[4, 3, _AA] = 0.5; L[4, 3, _WAE] = -1; L[4, 4, _BA] = 1; L[4, 5, _AB] = 0.5; L[4, 5, _WBE] = -1
    L[4, 6, _BB] = 1
    # midpoint of edge k against the line of edge j: p = w + b / 2, v = a
    L[5, 0, _W] = 1; L[5, 0, _WB] = 1; L[5, 0, _C] = 0.25; L[5, 1, _WA] = 1; L[5, 1, _B] = 0.5; L[5, 2, _A] = 1
    L[5, 3, _WAE] = 1; L[5, 3, _BA] = 0.5; L[5, 4, _AA] = 1; L[5, 5, _WBE] = 1; L[5, 5, _BB] = 0.5
    L[5, 6, _AB] = 1
    return L


#: Weight of each point-line primitive: a node belongs to two edges, a midpoint to one.
_PW = np.array([0.5, 0.5, 0.5, 0.5, 1.0, 1.0])
#: Which edge's line each point-line primitive measures against (0: edge j, 1: edge k).
_PLINE = np.array([1, 1, 0, 0, 1, 0], dtype=np.int64)


_PL = _point_line_maps()

#: The nonzeros of each row of every point-line map, in order: ``_PL_COUNT[p, i]`` of them,
#: at ``_PL_INDEX[p, i, :count]`` with the coefficients ``_PL_COEF[p, i, :count]``
#: (constants of the compiled kernels, which scatter the primitives' Hessians through them).
_PL_COUNT = np.count_nonzero(_PL, axis=2).astype(np.int64)
_PL_INDEX = np.zeros(_PL.shape, dtype=np.int64)
_PL_COEF = np.zeros(_PL.shape)
for _p, _i in np.ndindex(*_PL.shape[:2]):
    _nz = np.flatnonzero(_PL[_p, _i])
    _PL_INDEX[_p, _i, :len(_nz)] = _nz
    _PL_COEF[_p, _i, :len(_nz)] = _PL[_p, _i, _nz]
del _p, _i, _nz


# --- scalar smooth functions: value, first and second derivative -------------------------
@njit(cache=True)
def _smoothstep(x):
    """C2 quintic step ``S(x) = 10 x^3 - 15 x^4 + 6 x^5`` on [0, 1] (0 below, 1 above)."""
    if x <= 0.0:
        return 0.0, 0.0, 0.0
    if x >= 1.0:
        return 1.0, 0.0, 0.0
    return (x * x * x * (10.0 + x * (-15.0 + 6.0 * x)), 30.0 * x * x * (1.0 - x) * (1.0 - x),
            60.0 * x * (1.0 - x) * (1.0 - 2.0 * x))


@njit(cache=True)
def _window(rho, d0, d1):
    """Window ``chi(rho)`` of a line parameter: 1 on [d0, 1 - d1], 0 outside (-d0, 1 + d1)
    (``d0, d1``: half-widths of the transitions round the start and end node)."""
    if rho <= -d0 or rho >= 1.0 + d1:
        return 0.0, 0.0, 0.0
    if rho < d0:
        k = 0.5 / d0
        s0, s1, s2 = _smoothstep((rho + d0) * k)
        return s0, s1 * k, s2 * k * k
    if rho > 1.0 - d1:
        k = 0.5 / d1
        s0, s1, s2 = _smoothstep((1.0 + d1 - rho) * k)
        return s0, -s1 * k, s2 * k * k
    return 1.0, 0.0, 0.0


@njit(cache=True)
def _mollifier(c, c0, c1):
    """``m(sin^2 phi)``: 0 for nearly parallel edges, 1 for crossing ones."""
    k = 1.0 / (c1 - c0)
    s0, s1, s2 = _smoothstep((c - c0) * k)
    return s0, s1 * k, s2 * k * k


@njit(cache=True)
def barrier(x, xlo):
    """``b(x) = -(x - 1)^2 ln x`` for ``xlo <= x < 1``, 0 for ``x >= 1``, its quadratic
    Taylor polynomial at ``xlo`` below; returns ``(b, b', b'')``."""
    if x >= 1.0:
        return 0.0, 0.0, 0.0
    if x >= xlo:
        lx = math.log(x)
        d = x - 1.0
        return -d * d * lx, -2.0 * d * lx - d * d / x, -2.0 * lx - 4.0 * d / x + d * d / (x * x)
    lx = math.log(xlo)
    d = xlo - 1.0
    b0 = -d * d * lx
    b1 = -2.0 * d * lx - d * d / xlo
    b2 = -2.0 * lx - 4.0 * d / xlo + d * d / (xlo * xlo)
    e = x - xlo
    return b0 + e * (b1 + 0.5 * e * b2), b1 + e * b2, b2


# --- second-order forward jets in slots: value V[i], gradient G[i], Hessian H[i] ----------
# The jet operations are compiled into their callers (register_jitable) for integer slots,
# once: as njit functions, numba compiled one copy per distinct literal slot number at a
# call site (half a second each, 15 copies, most of the contact kernels' first compile).
@register_jitable
def _jvar(V, G, H, slot, value, index):
    V[slot] = value
    G[slot, :] = 0.0
    H[slot, :, :] = 0.0
    G[slot, index] = 1.0


@register_jitable
def _jmul(V, G, H, a, b, c):
    """Jet ``c = a b`` (``c`` distinct from ``a`` and ``b``)."""
    n = G.shape[1]
    va, vb = V[a], V[b]
    for i in range(n):
        G[c, i] = va * G[b, i] + vb * G[a, i]
    for i in range(n):
        gai = G[a, i]
        gbi = G[b, i]
        for k in range(n):
            H[c, i, k] = va * H[b, i, k] + vb * H[a, i, k] + gai * G[b, k] + gbi * G[a, k]
    V[c] = va * vb


@register_jitable
def _jlin(V, G, H, alpha, a, beta, b, c):
    """Jet ``c = alpha a + beta b`` (``c`` may be ``a`` or ``b``)."""
    n = G.shape[1]
    for i in range(n):
        G[c, i] = alpha * G[a, i] + beta * G[b, i]
        for k in range(n):
            H[c, i, k] = alpha * H[a, i, k] + beta * H[b, i, k]
    V[c] = alpha * V[a] + beta * V[b]


@register_jitable
def _jfun(V, G, H, f0, f1, f2, a, c):
    """Jet ``c = f(a)`` from ``f, f', f''`` at ``V[a]`` (``c`` may be ``a``)."""
    n = G.shape[1]
    for i in range(n):
        gi = G[a, i]
        for k in range(n):
            H[c, i, k] = f1 * H[a, i, k] + f2 * gi * G[a, k]
    for i in range(n):
        G[c, i] = f1 * G[a, i]
    V[c] = f0


@njit(cache=True)
def _jgauge(V, G, H, P, u, out, w, ih, it, k):
    """Jet of one strand's gauge ``rho = ((u^2 / h^2)^k + ((P - u^2) / t^2)^k)^(1 / 2k)``
    (see :func:`_gap_value`) into ``out``; ``w`` is a scratch slot; ``ih = 1 / h^2``,
    ``it = 1 / t^2``."""
    _jmul(V, G, H, u, u, w)                        # (Delta . e1)^2
    _jlin(V, G, H, -it, w, it, P, out)             # the rest, across the height, over t^2
    _jlin(V, G, H, ih, w, 0.0, w, w)
    if k > 1:
        for slot in (w, out):
            x = V[slot]
            x2 = x * x
            _jfun(V, G, H, x2 * x2, 4.0 * x2 * x, 12.0 * x2, slot, slot)
    _jlin(V, G, H, 1.0, w, 1.0, out, out)
    r = V[out]
    e = 0.5 / k
    q = r ** e
    _jfun(V, G, H, q, e * q / r, e * (e - 1.0) * q / (r * r), out, out)


@njit(cache=True)
def _jgap(V, G, H, P, uA, uB, out, w1, w2, w3, w4, prm, invf):
    """Jet of ``gamma = 2 rho_A rho_B / (f (rho_A + rho_B)) - 1`` (see :func:`_gap_value`)
    into ``out``; ``w1..w4`` are scratch slots."""
    k = 4 if prm[_POW] > 3.0 else 1
    _jgauge(V, G, H, P, uA, w1, w3, prm[_IH], prm[_IT], k)
    _jgauge(V, G, H, P, uB, w2, w3, prm[_IH], prm[_IT], k)
    _jmul(V, G, H, w1, w2, w4)
    _jlin(V, G, H, 1.0, w1, 1.0, w2, w3)
    d = V[w3]
    _jfun(V, G, H, 1.0 / d, -1.0 / (d * d), 2.0 / (d * d * d), w3, w3)
    _jmul(V, G, H, w4, w3, w1)
    _jlin(V, G, H, 2.0 * invf, w1, 0.0, w1, out)
    V[out] -= 1.0


@njit(cache=True)
def _gauge_value(P, u, ih, it, k):
    a = u * u * ih
    b = (P - u * u) * it
    if k > 1:
        a2, b2 = a * a, b * b
        return (a2 * a2 + b2 * b2) ** 0.125
    return math.sqrt(a + b)


@njit(cache=True)
def _gap_value(P, uA, uB, prm, invf):
    """Relative gap ``gamma = |Delta| / (f D) - 1`` of a separation ``Delta`` with
    ``P = |Delta|^2`` and ``u_X = Delta . e1_X``: ``1 + gamma`` is the harmonic mean of the
    two strands' gauges ``rho_X = ((u_X / h)^8 + ((P - u_X^2) / t^2)^4)^(1/8)`` (exponent 2,
    a circle, for a capsule), over ``f``."""
    k = 4 if prm[_POW] > 3.0 else 1
    ra = _gauge_value(P, uA, prm[_IH], prm[_IT], k)
    rb = _gauge_value(P, uB, prm[_IH], prm[_IT], k)
    return 2.0 * ra * rb * invf / (ra + rb) - 1.0


# --- one pair ----------------------------------------------------------------------------
@njit(cache=True)
def _e1(q, e, J):
    """``e1(q)`` (homogeneous quadratic, ``|e1| = |q|^2``) and its Jacobian (3, 4)."""
    q0, q1, q2, q3 = q[0], q[1], q[2], q[3]
    e[0] = q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3
    e[1] = 2.0 * (q1 * q2 + q0 * q3)
    e[2] = 2.0 * (q1 * q3 - q0 * q2)
    J[0, 0] = 2 * q0; J[0, 1] = 2 * q1; J[0, 2] = -2 * q2; J[0, 3] = -2 * q3
    J[1, 0] = 2 * q3; J[1, 1] = 2 * q2; J[1, 2] = 2 * q1; J[1, 3] = 2 * q0
    J[2, 0] = -2 * q2; J[2, 1] = 2 * q3; J[2, 2] = -2 * q0; J[2, 3] = 2 * q1


@njit(cache=True)
def _pair_vectors(X, Q, j, jn, k, kn, vec, J):
    """Rows of ``vec``: a, b, w, e1_A, e1_B; ``J[0], J[1]``: the Jacobians of e1_A, e1_B."""
    for m in range(3):
        vec[0, m] = X[jn, m] - X[j, m]
        vec[1, m] = X[kn, m] - X[k, m]
        vec[2, m] = X[k, m] - X[j, m]
    _e1(Q[j], vec[3], J[0])
    _e1(Q[k], vec[4], J[1])


@njit(cache=True)
def _point_line_inputs(PL, p, z, y):
    """The seven inputs ``y = PL[p] z`` of point-line primitive ``p`` (:func:`_point_line_maps`)."""
    for i in range(7):
        acc = 0.0
        for kk in range(_NZ):
            acc += PL[p, i, kk] * z[kk]
        y[i] = acc


@njit(cache=True)
def _dots(vec, z):
    for i in range(_NZ):
        u = vec[_ZU[i]]
        v = vec[_ZV[i]]
        z[i] = u[0] * v[0] + u[1] * v[1] + u[2] * v[2]


@njit(cache=True)
def _pair_value(z, prm, invf, PL, y, wd, we):
    """Contact energy of one pair from its 12 dot products (values only).

    Returns ``(energy, active, invalid, ratio)``: ``active`` if any primitive has a nonzero
    weight inside the barrier's range, ``invalid`` if a weighted primitive's centrelines
    meet (``|Delta|`` below ``sqrt(pmin)``), ``ratio`` the smallest ``|Delta| / (f D)`` of
    the weighted primitives (inf if none, 0 if invalid); ``y`` is scratch (7,), ``wd`` (2, 2)
    the window half-widths of edges j and k round their start and end nodes for the
    point-line primitives, ``we`` those of the edge-edge primitive."""
    width, kappa, xlo = prm[_WIDTH], prm[_KAPPA], prm[_XLO]
    A, B, C = z[_A], z[_B], z[_C]
    AC = A * C
    Dt = AC - B * B
    m, _, _ = _mollifier(Dt / AC, prm[_C0], prm[_C1])
    energy = 0.0
    active = False
    invalid = False
    ratio = np.inf
    if m > 0.0:
        s = (C * z[_WA] - B * z[_WB]) / Dt
        r = (B * z[_WA] - A * z[_WB]) / Dt
        ws, _, _ = _window(s, we[0, 0], we[0, 1])
        wr, _, _ = _window(r, we[1, 0], we[1, 1])
        if ws * wr > 0.0:
            P = z[_W] + r * z[_WB] - s * z[_WA]
            if P <= prm[_PMIN]:
                invalid = True
                ratio = 0.0
            else:
                uA = z[_WAE] + r * z[_BA] - s * z[_AA]
                uB = z[_WBE] + r * z[_BB] - s * z[_AB]
                g = _gap_value(P, uA, uB, prm, invf)
                ratio = min(ratio, g + 1.0)
                x = g / width
                if x < 1.0:
                    b, _, _ = barrier(x, xlo)
                    energy += m * ws * wr * kappa * b
                    active = True
    # point-line primitives, always on: end points and midpoints against the other line
    for p in range(6):
        _point_line_inputs(PL, p, z, y)
        rho = y[1] / y[2]
        e = _PLINE[p]
        w, _, _ = _window(rho, wd[e, 0], wd[e, 1])
        if w > 0.0:
            P = y[0] - y[1] * rho
            if P <= prm[_PMIN]:
                invalid = True
                ratio = 0.0
                continue
            uA = y[3] - rho * y[4]
            uB = y[5] - rho * y[6]
            g = _gap_value(P, uA, uB, prm, invf)
            ratio = min(ratio, g + 1.0)
            x = g / width
            if x < 1.0:
                b, _, _ = barrier(x, xlo)
                energy += _PW[p] * w * kappa * b
                active = True
    return energy, active, invalid, ratio


@njit(cache=True)
def _pair_jets(z, prm, invf, PL, V, G, H, V7, G7, H7, Fz, Fzz, y, wd, we):
    """Energy of one pair and its exact first (``Fz``) and second (``Fzz``) derivatives in z."""
    width, kappa, xlo = prm[_WIDTH], prm[_KAPPA], prm[_XLO]
    for i in range(_NZ):
        _jvar(V, G, H, i, z[i], i)
    # slots 12..: temporaries of the edge-edge primitive and of the mollifier
    AC, BB, Dt, iDt, s, r, t1, t2, t3, P, uA, uB, gam, E, M, S = range(12, 28)
    V[E] = 0.0
    G[E, :] = 0.0
    H[E, :, :] = 0.0
    ac = z[_A] * z[_C]
    m0, _, _ = _mollifier((ac - z[_B] * z[_B]) * (1.0 / ac), prm[_C0], prm[_C1])  # the jets' arithmetic
    if m0 > 0.0:  # crossing edges: the edge-edge primitive
        _jmul(V, G, H, _A, _C, AC)
        _jmul(V, G, H, _B, _B, BB)
        _jlin(V, G, H, 1.0, AC, -1.0, BB, Dt)
        # mollifier m(Dt / AC) into M (through t1 = 1 / AC)
        _jfun(V, G, H, 1.0 / V[AC], -1.0 / (V[AC] * V[AC]), 2.0 / (V[AC] * V[AC] * V[AC]), AC, t1)
        _jmul(V, G, H, Dt, t1, t2)
        m0, m1, m2 = _mollifier(V[t2], prm[_C0], prm[_C1])
        _jfun(V, G, H, m0, m1, m2, t2, M)
        d = V[Dt]
        _jfun(V, G, H, 1.0 / d, -1.0 / (d * d), 2.0 / (d * d * d), Dt, iDt)
        _jmul(V, G, H, _C, _WA, t1)
        _jmul(V, G, H, _B, _WB, t2)
        _jlin(V, G, H, 1.0, t1, -1.0, t2, t1)
        _jmul(V, G, H, t1, iDt, s)
        _jmul(V, G, H, _B, _WA, t1)
        _jmul(V, G, H, _A, _WB, t2)
        _jlin(V, G, H, 1.0, t1, -1.0, t2, t1)
        _jmul(V, G, H, t1, iDt, r)
        ws0, ws1, ws2 = _window(V[s], we[0, 0], we[0, 1])
        wr0, wr1, wr2 = _window(V[r], we[1, 0], we[1, 1])
        if ws0 * wr0 > 0.0:
            # P = W + r Wb - s Wa, uA = wA + r bA - s aA, uB = wB + r bB - s aB
            _jmul(V, G, H, r, _WB, t1)
            _jmul(V, G, H, s, _WA, t2)
            _jlin(V, G, H, 1.0, t1, -1.0, t2, t1)
            _jlin(V, G, H, 1.0, _W, 1.0, t1, P)
            _jmul(V, G, H, r, _BA, t1)
            _jmul(V, G, H, s, _AA, t2)
            _jlin(V, G, H, 1.0, t1, -1.0, t2, t1)
            _jlin(V, G, H, 1.0, _WAE, 1.0, t1, uA)
            _jmul(V, G, H, r, _BB, t1)
            _jmul(V, G, H, s, _AB, t2)
            _jlin(V, G, H, 1.0, t1, -1.0, t2, t1)
            _jlin(V, G, H, 1.0, _WBE, 1.0, t1, uB)
            _jgap(V, G, H, P, uA, uB, gam, t1, t2, t3, iDt, prm, invf)
            x = V[gam] / width
            if x < 1.0:
                b0, b1, b2 = barrier(x, xlo)
                _jfun(V, G, H, kappa * b0, kappa * b1 / width, kappa * b2 / (width * width), gam, gam)
                _jfun(V, G, H, ws0, ws1, ws2, s, s)
                _jfun(V, G, H, wr0, wr1, wr2, r, r)
                _jmul(V, G, H, s, r, t1)
                _jmul(V, G, H, t1, M, t2)
                _jmul(V, G, H, t2, gam, E)
    # weighted sum of the point-line primitives in S, then E += S
    V[S] = 0.0
    G[S, :] = 0.0
    H[S, :, :] = 0.0
    pp, pv, vv, peA, veA, peB, veB, ivv, rho, q1, q2, q3, Pq, uAq, uBq, gq = range(16)
    any_active = False
    for p in range(6):
        _point_line_inputs(PL, p, z, y)
        rho0 = y[1] / y[2]
        e = _PLINE[p]
        w0, w1, w2 = _window(rho0, wd[e, 0], wd[e, 1])
        if w0 <= 0.0:
            continue
        Pv = y[0] - y[1] * rho0
        g0 = _gap_value(Pv, y[3] - rho0 * y[4], y[5] - rho0 * y[6], prm, invf)
        if g0 / width >= 1.0:
            continue
        for i in range(7):
            _jvar(V7, G7, H7, i, y[i], i)
        d = y[2]
        _jfun(V7, G7, H7, 1.0 / d, -1.0 / (d * d), 2.0 / (d * d * d), vv, ivv)
        _jmul(V7, G7, H7, pv, ivv, rho)
        _jmul(V7, G7, H7, pv, rho, q1)
        _jlin(V7, G7, H7, 1.0, pp, -1.0, q1, Pq)
        _jmul(V7, G7, H7, rho, veA, q1)
        _jlin(V7, G7, H7, 1.0, peA, -1.0, q1, uAq)
        _jmul(V7, G7, H7, rho, veB, q1)
        _jlin(V7, G7, H7, 1.0, peB, -1.0, q1, uBq)
        _jgap(V7, G7, H7, Pq, uAq, uBq, gq, q1, q2, q3, ivv, prm, invf)
        x = V7[gq] / width
        b0, b1, b2 = barrier(x, xlo)
        _jfun(V7, G7, H7, kappa * b0, kappa * b1 / width, kappa * b2 / (width * width), gq, gq)
        _jfun(V7, G7, H7, _PW[p] * w0, _PW[p] * w1, _PW[p] * w2, rho, rho)
        _jmul(V7, G7, H7, rho, gq, q1)
        # S += L^T (jet in y), L = PL[p] (= _PL): through its few nonzeros per row, in order
        count, index, coef = _PL_COUNT[p], _PL_INDEX[p], _PL_COEF[p]
        V[S] += V7[q1]
        for i in range(7):
            gi = G7[q1, i]
            for a in range(count[i]):
                G[S, index[i, a]] += coef[i, a] * gi
        for i in range(7):
            for i2 in range(7):
                hv = H7[q1, i, i2]
                if hv == 0.0:
                    continue
                for a in range(count[i]):
                    kk = index[i, a]
                    c = coef[i, a]
                    for b in range(count[i2]):
                        H[S, kk, index[i2, b]] += c * coef[i2, b] * hv
        any_active = True
    if any_active:
        _jlin(V, G, H, 1.0, E, 1.0, S, E)
    for i in range(_NZ):
        Fz[i] = G[E, i]
        for k in range(_NZ):
            Fzz[i, k] = H[E, i, k]
    return V[E]


@njit(cache=True)
def _chain(vec, J, Fz, Fzz, VC, Gd, T, g20, H20):
    """Gradient and Hessian in the pair's 20 unknowns ``[P0, P1, P2, P3, qA, qB]`` from the
    derivatives in the 12 dot products."""
    Gd[:, :] = 0.0
    for i in range(_NZ):
        iu, iv = _ZU[i], _ZV[i]
        u, v = vec[iu], vec[iv]
        if iv < 3:  # position . position
            for p in range(4):
                cu, cv = VC[iu, p], VC[iv, p]
                for m in range(3):
                    Gd[i, 3 * p + m] = cu * v[m] + cv * u[m]
        else:  # position . e1
            X = iv - 3
            off = 12 + 4 * X
            for p in range(4):
                cu = VC[iu, p]
                for m in range(3):
                    Gd[i, 3 * p + m] = cu * v[m]
            for l in range(4):
                Gd[i, off + l] = u[0] * J[X, 0, l] + u[1] * J[X, 1, l] + u[2] * J[X, 2, l]
    for d in range(_NDOF):
        acc = 0.0
        for i in range(_NZ):
            acc += Fz[i] * Gd[i, d]
        g20[d] = acc
    for i in range(_NZ):
        for d in range(_NDOF):
            acc = 0.0
            for k in range(_NZ):
                acc += Fzz[i, k] * Gd[k, d]
            T[i, d] = acc
    for d in range(_NDOF):
        for d2 in range(_NDOF):
            acc = 0.0
            for i in range(_NZ):
                acc += Gd[i, d] * T[i, d2]
            H20[d, d2] = acc
    # second derivatives of the dot products themselves
    for i in range(_NZ):
        F = Fz[i]
        if F == 0.0:
            continue
        iu, iv = _ZU[i], _ZV[i]
        u = vec[iu]
        if iv < 3:
            for p in range(4):
                for p2 in range(4):
                    c = F * (VC[iu, p] * VC[iv, p2] + VC[iv, p] * VC[iu, p2])
                    if c != 0.0:
                        for m in range(3):
                            H20[3 * p + m, 3 * p2 + m] += c
        else:
            X = iv - 3
            off = 12 + 4 * X
            for p in range(4):
                cu = F * VC[iu, p]
                if cu != 0.0:
                    for m in range(3):
                        for l in range(4):
                            h = cu * J[X, m, l]
                            H20[3 * p + m, off + l] += h
                            H20[off + l, 3 * p + m] += h
            # sum_m u_m d^2 e1_m / dq^2 (constant matrices of the quadratic form)
            u0, u1, u2 = 2.0 * F * u[0], 2.0 * F * u[1], 2.0 * F * u[2]
            H20[off, off] += u0; H20[off + 1, off + 1] += u0
            H20[off + 2, off + 2] -= u0; H20[off + 3, off + 3] -= u0
            H20[off + 1, off + 2] += u1; H20[off + 2, off + 1] += u1
            H20[off, off + 3] += u1; H20[off + 3, off] += u1
            H20[off + 1, off + 3] += u2; H20[off + 3, off + 1] += u2
            H20[off, off + 2] -= u2; H20[off + 2, off] -= u2


@njit(cache=True)
def _pair_dofs(j, jn, k, kn, dofs):
    for m in range(3):
        dofs[m] = BLOCK * j + m
        dofs[3 + m] = BLOCK * jn + m
        dofs[6 + m] = BLOCK * k + m
        dofs[9 + m] = BLOCK * kn + m
    for l in range(4):
        dofs[12 + l] = BLOCK * j + 3 + l
        dofs[16 + l] = BLOCK * k + 3 + l


@njit(cache=True)
def _pair_ends(pairs, n, N):
    """Edges ``j, k`` of pair ``n`` and the nodes after them, ``jn, kn`` (edge ``i`` runs
    from node ``i`` to ``i + 1``, the last one back to node 0)."""
    j, k = pairs[n, 0], pairs[n, 1]
    return j, j + 1 if j + 1 < N else 0, k, k + 1 if k + 1 < N else 0


@njit(cache=True)
def contact_values(X, Q, pairs, factor, wdelta, wedge, prm, PL):
    """Per candidate pair: energy, active flag, invalid flag and smallest primitive ratio
    ``|Delta| / (f D)`` (values only; ``factor`` is ``f`` per pair, 0 for left-out pairs;
    ``wdelta`` (N, 2) the window half-widths of every edge round its start and end node, in
    its line parameter, for the point-line primitives, ``wedge`` for the edge-edge one)."""
    N = X.shape[0]
    m = pairs.shape[0]
    energy = np.zeros(m)
    active = np.zeros(m, dtype=np.bool_)
    invalid = np.zeros(m, dtype=np.bool_)
    ratio = np.full(m, np.inf)
    vec = np.empty((5, 3))
    J = np.empty((2, 3, 4))
    z = np.empty(_NZ)
    y = np.empty(7)
    wd = np.empty((2, 2))
    we = np.empty((2, 2))
    for n in range(m):
        f = factor[n]
        if f <= 0.0:
            continue
        j, jn, k, kn = _pair_ends(pairs, n, N)
        _pair_vectors(X, Q, j, jn, k, kn, vec, J)
        _dots(vec, z)
        wd[0, 0], wd[0, 1], wd[1, 0], wd[1, 1] = wdelta[j, 0], wdelta[j, 1], wdelta[k, 0], wdelta[k, 1]
        we[0, 0], we[0, 1], we[1, 0], we[1, 1] = wedge[j, 0], wedge[j, 1], wedge[k, 0], wedge[k, 1]
        e, a, bad, rt = _pair_value(z, prm, 1.0 / f, PL, y, wd, we)
        energy[n] = e
        active[n] = a
        invalid[n] = bad
        ratio[n] = rt
    return energy, active, invalid, ratio


@njit(cache=True)
def contact_assemble(X, Q, pairs, factor, wdelta, wedge, prm, PL, free, dfix, grad, jtheta):
    """Add the contact energy's gradient (into ``grad``, all 7N unknowns) and Hessian of the
    given (active) pairs; the Hessian is split like :func:`ringfold.der._kernels.assemble`.

    Returns ``(energy, rows, cols, vals, nnz, quad, forces)``: the free-free COO triplets,
    ``quad = dfix^T H_fixed,fixed dfix`` and the contact force on every node
    (``-dE_c / dx``, (N, 3), in ``GJ / R0^2``).
    """
    N = X.shape[0]
    m = pairs.shape[0]
    cap = m * _NDOF * _NDOF
    rows = np.empty(cap, dtype=np.int64)
    cols = np.empty(cap, dtype=np.int64)
    vals = np.empty(cap)
    forces = np.zeros((N, 3))
    vec = np.empty((5, 3))
    J = np.empty((2, 3, 4))
    z = np.empty(_NZ)
    V = np.empty(28)
    G = np.empty((28, _NZ))
    H = np.empty((28, _NZ, _NZ))
    V7 = np.empty(16)
    G7 = np.empty((16, 7))
    H7 = np.empty((16, 7, 7))
    Fz = np.empty(_NZ)
    Fzz = np.empty((_NZ, _NZ))
    Gd = np.empty((_NZ, _NDOF))
    T = np.empty((_NZ, _NDOF))
    g20 = np.empty(_NDOF)
    H20 = np.empty((_NDOF, _NDOF))
    dofs = np.empty(_NDOF, dtype=np.int64)
    y = np.empty(7)
    wd = np.empty((2, 2))
    we = np.empty((2, 2))
    energy = 0.0
    nnz = 0
    quad = 0.0
    for n in range(m):
        f = factor[n]
        if f <= 0.0:
            continue
        j, jn, k, kn = _pair_ends(pairs, n, N)
        _pair_vectors(X, Q, j, jn, k, kn, vec, J)
        _dots(vec, z)
        wd[0, 0], wd[0, 1], wd[1, 0], wd[1, 1] = wdelta[j, 0], wdelta[j, 1], wdelta[k, 0], wdelta[k, 1]
        we[0, 0], we[0, 1], we[1, 0], we[1, 1] = wedge[j, 0], wedge[j, 1], wedge[k, 0], wedge[k, 1]
        energy += _pair_jets(z, prm, 1.0 / f, PL, V, G, H, V7, G7, H7, Fz, Fzz, y, wd, we)
        _chain(vec, J, Fz, Fzz, _VC, Gd, T, g20, H20)
        _pair_dofs(j, jn, k, kn, dofs)
        for mm in range(3):
            forces[j, mm] -= g20[mm]
            forces[jn, mm] -= g20[3 + mm]
            forces[k, mm] -= g20[6 + mm]
            forces[kn, mm] -= g20[9 + mm]
        nnz, qd = _scatter(dofs, g20, H20, free, dfix, grad, rows, cols, vals, nnz, jtheta, False)
        quad += qd
    return energy, rows, cols, vals, nnz, quad, forces


# --- true distances (reports and the crossing check) -------------------------------------
@njit(cache=True)
def segment_closest_points(p0, p1, q0, q1):
    """Closest points ``p0 + s (p1 - p0)``, ``q0 + r (q1 - q0)`` of two segments, ``s, r``
    in [0, 1]: minimize over the square, on an edge when the interior minimum lies outside
    (or the segments are parallel). Returns ``(s, r, squared distance)``."""
    a0, a1, a2 = p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]
    b0, b1, b2 = q1[0] - q0[0], q1[1] - q0[1], q1[2] - q0[2]
    w0, w1, w2 = q0[0] - p0[0], q0[1] - p0[1], q0[2] - p0[2]
    A = a0 * a0 + a1 * a1 + a2 * a2
    B = a0 * b0 + a1 * b1 + a2 * b2
    C = b0 * b0 + b1 * b1 + b2 * b2
    Wa = w0 * a0 + w1 * a1 + w2 * a2
    Wb = w0 * b0 + w1 * b1 + w2 * b2
    Dt = A * C - B * B
    # f(s, r) = |w + r b - s a|^2 is convex: try the interior stationary point, else
    # the minimum lies on one of the four edges of the parameter square
    best_s, best_r, best = 0.0, 0.0, np.inf
    if Dt > 1e-14 * A * C:
        s = (C * Wa - B * Wb) / Dt
        r = (B * Wa - A * Wb) / Dt
        if 0.0 <= s <= 1.0 and 0.0 <= r <= 1.0:
            best_s, best_r = s, r
            best = -1.0
    if best < 0.0:
        s, r = best_s, best_r
        d0, d1, d2 = w0 + r * b0 - s * a0, w1 + r * b1 - s * a1, w2 + r * b2 - s * a2
        return s, r, d0 * d0 + d1 * d1 + d2 * d2
    for side in range(4):
        if side < 2:  # s fixed at 0 or 1, r free
            s = float(side)
            r = (s * B - Wb) / C if C > 0.0 else 0.0
            r = min(1.0, max(0.0, r))
        else:  # r fixed, s free
            r = float(side - 2)
            s = (Wa + r * B) / A if A > 0.0 else 0.0
            s = min(1.0, max(0.0, s))
        d0, d1, d2 = w0 + r * b0 - s * a0, w1 + r * b1 - s * a1, w2 + r * b2 - s * a2
        dd = d0 * d0 + d1 * d1 + d2 * d2
        if dd < best:
            best, best_s, best_r = dd, s, r
    return best_s, best_r, best


@njit(cache=True)
def pair_gaps(X, Q, pairs, factor, prm):
    """True relative gaps ``|Delta| / (f D) - 1`` of the segment pairs (closest points of
    the segments themselves, unit ``e1``; :func:`_gap_value`), with the out-of-plane share
    ``(n . e1)^2`` of the separation (mean of the two strands: 1 stacked, 0 side by side)
    and the closest parameters."""
    N = X.shape[0]
    m = pairs.shape[0]
    gap = np.full(m, np.inf)
    stack = np.zeros(m)
    par = np.zeros((m, 2))
    work = np.empty(12)
    Jd = np.empty((3, 4))
    for n in range(m):
        f = factor[n]
        if f <= 0.0:
            continue
        j, jn, k, kn = _pair_ends(pairs, n, N)
        s, r, dd = segment_closest_points(X[j], X[jn], X[k], X[kn])
        par[n, 0], par[n, 1] = s, r
        gap[n], stack[n] = _segment_gap(X, Q, j, jn, k, kn, s, r, dd, f, prm, work, Jd)
    return gap, stack, par


@njit(cache=True)
def _segment_gap(X, Q, j, jn, k, kn, s, r, dd, f, prm, work, Jd):
    """True relative gap and out-of-plane share of edges ``j`` and ``k`` (of
    :func:`pair_gaps`), from their closest parameters ``s, r`` and squared distance ``dd``;
    ``work`` is scratch (12,), ``Jd`` (3, 4)."""
    if dd == 0.0:
        return -1.0, 0.0
    e = work[0:3]
    nv = work[3:6]
    u = work[6:8]
    for c in range(3):
        nv[c] = X[k, c] + r * (X[kn, c] - X[k, c]) - X[j, c] - s * (X[jn, c] - X[j, c])
    sh = 0.0
    for side in range(2):
        _e1(Q[j] if side == 0 else Q[k], e, Jd)
        u[side] = (nv[0] * e[0] + nv[1] * e[1] + nv[2] * e[2]) / (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]) ** 0.5
        sh += 0.5 * u[side] * u[side] / dd
    return _gap_value(dd, u[0], u[1], prm, 1.0 / f), sh


@njit(cache=True)
def motion_crosses(X0, X1, pairs, eps):
    """Whether the straight-line motion ``X0 -> X1`` brings the centrelines of a pair within
    ``eps`` (conservative advancement: from ``tau``, the pair cannot close by more than its
    largest node displacement twice over before ``tau + (d - eps / 2) / (2 max |dX|)``)."""
    N = X0.shape[0]
    p0 = np.empty(3)
    p1 = np.empty(3)
    q0 = np.empty(3)
    q1 = np.empty(3)
    for n in range(pairs.shape[0]):
        j, jn, k, kn = _pair_ends(pairs, n, N)
        vmax = 0.0
        for node in (j, jn, k, kn):
            dx = X1[node, 0] - X0[node, 0]
            dy = X1[node, 1] - X0[node, 1]
            dz = X1[node, 2] - X0[node, 2]
            vmax = max(vmax, math.sqrt(dx * dx + dy * dy + dz * dz))
        bound = 2.0 * vmax
        tau = 0.0
        for _ in range(100000):
            d = _distance_at(X0, X1, j, jn, k, kn, tau, p0, p1, q0, q1)
            if d < eps:
                return True
            if tau >= 1.0 or bound == 0.0:
                break
            tau = min(1.0, tau + (d - 0.5 * eps) / bound)
    return False


@njit(cache=True)
def closing_fraction(X0, Q0, X1, pairs, factor, prm):
    """Largest ``tau`` in [0, 1] such that along the straight-line motion ``X0 -> X1`` no
    pair's centreline distance falls below its target: ``D (1 + min(width, CLOSING gap))``
    for a pair at the true relative gap ``gap > 0`` (:func:`pair_gaps`; ``D = d0 / (1 +
    gap)`` its contact distance along its current separation ``d0``; ``CLOSING`` =
    :data:`CLOSING`), half ``d0`` for a pair already closer than ``D``. ``Q0``: the frames
    at the start. A pair outside the barrier may reach its edge, one inside it may close by
    half its gap.

    Conservative advancement, as in :func:`motion_crosses` (each step the distance less
    the target over twice the pair's largest node move, which bounds its closing speed);
    a pair stops the motion where its distance is within 1 % of the way from ``d0`` down
    to its target. A pair that slides along another closes far slower than that bound:
    after :data:`ADVANCE_ITERATIONS` steps the rest of its motion is sampled instead
    (:data:`ADVANCE_SAMPLES` points, then bisection to the first one below the target).
    A pair whose nodes move too little to reach the largest target a pair of its factor
    can have, ``f (1 + width)`` times the larger contact distance, is skipped before its
    gap is computed."""
    N = X0.shape[0]
    width = prm[_WIDTH]
    largest = min(prm[_IH], prm[_IT]) ** -0.5  # the larger contact distance
    p0 = np.empty(3)
    p1 = np.empty(3)
    q0 = np.empty(3)
    q1 = np.empty(3)
    work = np.empty(12)
    Jd = np.empty((3, 4))
    tau_max = 1.0
    moves = np.empty(N)
    for i in range(N):
        dx = X1[i, 0] - X0[i, 0]
        dy = X1[i, 1] - X0[i, 1]
        dz = X1[i, 2] - X0[i, 2]
        moves[i] = math.sqrt(dx * dx + dy * dy + dz * dz)
    for n in range(pairs.shape[0]):
        f = factor[n]
        if f <= 0.0:
            continue
        j, jn, k, kn = _pair_ends(pairs, n, N)
        bound = 2.0 * max(max(moves[j], moves[jn]), max(moves[k], moves[kn]))
        if bound == 0.0:
            continue
        s, r, dd = segment_closest_points(X0[j], X0[jn], X0[k], X0[kn])
        d0 = math.sqrt(dd)
        if d0 - bound * tau_max >= f * (1.0 + width) * largest:
            continue  # cannot reach any target before the motion is stopped anyway
        g0, _ = _segment_gap(X0, Q0, j, jn, k, kn, s, r, dd, f, prm, work, Jd)
        if g0 > 0.0:
            target = d0 / (1.0 + g0) * (1.0 + min(width, CLOSING * g0))
        else:
            target = 0.5 * d0
        if d0 - bound * tau_max >= target:
            continue
        close = 0.01 * (d0 - target)
        tau = 0.0
        for _ in range(ADVANCE_ITERATIONS):
            d = _distance_at(X0, X1, j, jn, k, kn, tau, p0, p1, q0, q1)
            if d - target <= close:
                tau_max = min(tau_max, tau)
                break
            tau += (d - target) / bound
            if tau >= tau_max:
                break
        else:
            # advancing slowly: the pair slides along itself, closing far slower than the
            # bound assumes; sample the rest of the motion and bisect to its first sample
            # below the target (not conservative between samples: the crossing check is)
            lo = tau
            for i in range(1, ADVANCE_SAMPLES + 1):
                hi = tau + (tau_max - tau) * i / ADVANCE_SAMPLES
                if _distance_at(X0, X1, j, jn, k, kn, hi, p0, p1, q0, q1) < target:
                    for _ in range(20):
                        mid = 0.5 * (lo + hi)
                        if _distance_at(X0, X1, j, jn, k, kn, mid, p0, p1, q0, q1) < target:
                            hi = mid
                        else:
                            lo = mid
                    tau_max = lo
                    break
                lo = hi
    return tau_max


@njit(cache=True)
def _distance_at(X0, X1, j, jn, k, kn, tau, p0, p1, q0, q1):
    """Distance of edges ``j`` and ``k`` at ``X0 + tau (X1 - X0)`` (``p0 .. q1`` scratch)."""
    for c in range(3):
        p0[c] = X0[j, c] + tau * (X1[j, c] - X0[j, c])
        p1[c] = X0[jn, c] + tau * (X1[jn, c] - X0[jn, c])
        q0[c] = X0[k, c] + tau * (X1[k, c] - X0[k, c])
        q1[c] = X0[kn, c] + tau * (X1[kn, c] - X0[kn, c])
    return math.sqrt(segment_closest_points(p0, p1, q0, q1)[2])


@njit(cache=True)
def verlet_pairs(X, mid_ref, reach, radius, pairs):
    """The pairs of a Verlet list, built for the edge midpoints ``mid_ref`` with ``reach``,
    whose midpoints of ``X`` lie within ``radius``: ``(pairs, True)``; ``(no pairs,
    False)`` when a midpoint has moved too far for the list to hold every such pair (a
    pair within ``radius`` now was within ``radius`` plus twice the largest move then)."""
    N = X.shape[0]
    mid = np.empty((N, 3))
    moved = 0.0
    for i in range(N):
        nxt = i + 1 if i + 1 < N else 0
        d2 = 0.0
        for c in range(3):
            mid[i, c] = 0.5 * (X[i, c] + X[nxt, c])
            d = mid[i, c] - mid_ref[i, c]
            d2 += d * d
        moved = max(moved, d2)
    if radius + 2.0 * math.sqrt(moved) > reach:
        return pairs[:0], False
    keep = np.zeros(pairs.shape[0], dtype=np.bool_)
    r2 = radius * radius
    for n in range(pairs.shape[0]):
        j, k = pairs[n, 0], pairs[n, 1]
        d2 = 0.0
        for c in range(3):
            d = mid[j, c] - mid[k, c]
            d2 += d * d
        keep[n] = d2 <= r2
    return pairs[keep], True


@njit(cache=True)
def box_pairs(lo, hi, s_mid, ell, length, min_arc, mid, reach):
    """Edge pairs ``(j, k)``, ``j < k``, sorted, whose boxes ``[lo, hi]`` (N, 3) overlap,
    more than two edges and ``min_arc`` (between their nearest ends, along the ring of
    length ``length``; ``s_mid`` the edges' arc-length midpoints, ``ell`` their lengths)
    apart, and, for ``reach > 0``, with midpoints ``mid`` within ``reach`` of each other.

    Sweep and prune: the boxes sorted by their low ``x``, each compared with those that
    start before it ends, O(N log N) plus the overlapping pairs (a KD-tree's work with no
    Python round trip, and for boxes of any size: an edge's swept box can be long where
    the rest of the ring barely moves)."""
    N = lo.shape[0]
    # both sorts on contiguous float64 arrays: numba compiles its quicksort once per array type
    start = np.empty(N)
    for a in range(N):
        start[a] = lo[a, 0]
    order = np.argsort(start)
    reach2 = reach * reach
    cap = 4 * N
    found = np.empty((cap, 2), dtype=np.int64)
    m = 0
    for a in range(N):
        i = order[a]
        for b in range(a + 1, N):
            k = order[b]
            if lo[k, 0] > hi[i, 0]:
                break
            if lo[k, 1] > hi[i, 1] or lo[i, 1] > hi[k, 1] or lo[k, 2] > hi[i, 2] or lo[i, 2] > hi[k, 2]:
                continue
            j, kk = min(i, k), max(i, k)
            steps = min(kk - j, N - (kk - j))
            if steps <= 2:
                continue
            ds = abs(s_mid[kk] - s_mid[j])
            if min(ds, length - ds) - 0.5 * (ell[j] + ell[kk]) < min_arc:
                continue
            if reach > 0.0:
                d2 = 0.0
                for c in range(3):
                    d = mid[j, c] - mid[kk, c]
                    d2 += d * d
                if d2 > reach2:
                    continue
            if m == cap:
                bigger = np.empty((2 * cap, 2), dtype=np.int64)
                for n in range(m):  # loops, not a slice assignment: numba compiles those slowly
                    bigger[n, 0] = found[n, 0]
                    bigger[n, 1] = found[n, 1]
                found = bigger
                cap *= 2
            found[m, 0] = j
            found[m, 1] = kk
            m += 1
    key = np.empty(m)  # j N + k, exact in float64 below 2^53
    for n in range(m):
        key[n] = float(found[n, 0] * N + found[n, 1])
    ranked = np.argsort(key)
    out = np.empty((m, 2), dtype=np.int64)
    for n in range(m):
        out[n, 0] = found[ranked[n], 0]
        out[n, 1] = found[ranked[n], 1]
    return out


# --- the model -------------------------------------------------------------------------------
@dataclass(frozen=True)
class ContactGeometry:
    """Resolved contact parameters of one problem, normalized with ``R0``.

    Attributes
    ----------
    in_plane, out_of_plane
        Contact distances ``t / R0`` (side by side along ``e2``) and ``h / R0`` (stacked
        along ``e1``).
    width
        Barrier width as a fraction of the contact distance.
    force_scale
        ``F_c`` in ``GJ / R0^2`` (see the module docstring).
    """

    in_plane: float
    out_of_plane: float
    width: float
    force_scale: float

    @property
    def largest(self) -> float:
        return max(self.in_plane, self.out_of_plane)

    @property
    def smallest(self) -> float:
        return min(self.in_plane, self.out_of_plane)


class SelfContact:
    """Candidate pairs, deployed-pair factors and the compiled contact energy of one ring.

    Parameters
    ----------
    geometry
        :class:`ContactGeometry`.
    ell
        Deployed edge lengths (N,), in ``R0``.
    X, Q
        Deployed nodes (N, 3) and edge quaternions (N, 4): pairs already within reach of
        the barrier there get the factor ``f`` of the module docstring.
    kink
        The mesh's largest turning per edge (rad): the edge-edge primitive starts at twice
        it (:data:`CROSSING_ANGLE_MAX` at most).
    """

    def __init__(self, geometry: ContactGeometry, ell: np.ndarray, X: np.ndarray, Q: np.ndarray,
                 kink: float = 0.15):
        self.geometry = geometry
        N = len(ell)
        self.N = N
        self.ell = np.asarray(ell, float)
        self.ell_max = float(self.ell.max())
        s_end = np.cumsum(self.ell)
        self.s_mid = s_end - 0.5 * self.ell
        self.length = float(s_end[-1])
        g = geometry
        self.exclusion = 2.0 * (1.0 + g.width) * g.largest
        phi0 = min(CROSSING_ANGLE_MAX, 2.0 * kink)
        prm = np.empty(_NPRM)
        # gauge exponent 8 (a rounded rectangle: nearly flat faces) for a section, 2 (a
        # circle) for a capsule
        prm[_POW] = 2.0 if g.in_plane == g.out_of_plane else 8.0
        prm[_IH] = g.out_of_plane ** -2.0
        prm[_IT] = g.in_plane ** -2.0
        prm[_WIDTH] = g.width
        prm[_KAPPA] = g.force_scale * g.width * g.in_plane
        prm[_XLO] = BARRIER_LOW
        prm[_C0] = math.sin(phi0) ** 2
        prm[_C1] = math.sin(2.0 * phi0) ** 2
        prm[_PMIN] = (1e-3 * g.smallest) ** 2
        self.prm = prm
        #: half-length of the window transitions round every node (the same on both sides)
        self.window = WINDOW * np.minimum(self.ell, np.roll(self.ell, 1))
        self.wdelta = np.stack([self.window / self.ell, np.roll(self.window, -1) / self.ell], axis=1)
        # the edge-edge windows extend a line by at most half the in-plane contact distance:
        # two crossing lines may meet there while the strands (turned at the node) do not
        edge_window = np.minimum(self.window, EDGE_WINDOW * g.in_plane)
        self.wedge = np.stack([edge_window / self.ell, np.roll(edge_window, -1) / self.ell], axis=1)
        #: KD-tree radius on edge midpoints that finds every pair a primitive can reach
        self.radius = (1.0 + g.width) * g.largest + self.ell_max + 2.0 * float(self.window.max())
        self._verlet: dict[str, tuple] = {}
        self._keys = np.zeros(0, dtype=np.int64)
        self._key_factor = np.zeros(0)
        self._close_pairs = np.zeros((0, 2), dtype=np.int64)
        self._close_factor = np.zeros(0)
        self._cells, self._cell = 1, self.length
        pairs = self.candidates(X)
        if len(pairs):
            ones = np.ones(len(pairs))
            _, _, _, ratio = contact_values(X, Q, pairs, ones, self.wdelta, self.wedge, prm, _PL)
            true_gap, _, _ = pair_gaps(X, Q, pairs, ones, prm)
            ratio = np.minimum(ratio, true_gap + 1.0)
            f = np.minimum(1.0, ratio / (1.0 + g.width) * (1.0 - 1e-9))
            close = f < 1.0
            self._close_pairs = pairs[close]
            self._close_factor = f[close]
            # every pair within FACTOR_SPREAD (arc length along both strands) of a close pair
            # takes the smallest factor around it: neighbouring pairs share nodes, and the
            # layers slide along each other, so they must share the reduced distance (and a
            # crossing zone has no barrier at its rim)
            cell = max(FACTOR_SPREAD, self.ell_max)
            self._cells = max(1, int(self.length // cell))
            self._cell = self.length / self._cells
            cj, ck = self._cell_of(pairs[close, 0]), self._cell_of(pairs[close, 1])
            keys, inverse = np.unique(cj * self._cells + ck, return_inverse=True)
            fmin = np.ones(len(keys))
            np.minimum.at(fmin, inverse, f[close])
            self._keys, self._key_factor = keys, fmin
        self._spread_keys, self._spread_factor = self._spread(self._keys, self._key_factor)

    def _spread(self, keys: np.ndarray, factor: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The cell pairs ``cj * cells + ck`` (sorted) that lie within the 3 x 3 cells round a
        close pair's key ``(kj, kk)`` or round ``(kk, kj)``, and the smallest factor of those
        keys for each: what :meth:`factors` gives a pair in those cells."""
        n = self._cells
        kj, kk = keys // n, keys % n
        spread = [((kj - a) % n) * n + (kk - b) % n for a in (-1, 0, 1) for b in (-1, 0, 1)]
        spread += [((kk - a) % n) * n + (kj - b) % n for a in (-1, 0, 1) for b in (-1, 0, 1)]
        spread = np.concatenate(spread) if len(keys) else np.zeros(0, dtype=np.int64)
        out, inverse = np.unique(spread, return_inverse=True)
        fmin = np.ones(len(out))
        np.minimum.at(fmin, inverse, np.tile(factor, 18))
        return out, fmin

    def _cell_of(self, edges: np.ndarray) -> np.ndarray:
        return np.minimum((self.s_mid[edges] // self._cell).astype(np.int64), self._cells - 1)

    @property
    def deployed_pairs(self) -> tuple[np.ndarray, np.ndarray]:
        """Edge pairs (m, 2) closer in the deployed shape than the barrier's reach, and
        their own factors ``f`` (before spreading; 0: left out)."""
        return self._close_pairs.copy(), np.where(self._close_factor < DEPLOYED_FACTOR_MIN, 0.0, self._close_factor)

    def _pairs_within(self, X: np.ndarray, radius: float, min_arc: float, list_name: str | None = None) -> np.ndarray:
        """Edge pairs with midpoints within ``radius``, more than two edges and ``min_arc``
        (between their nearest ends) apart along the ring; sorted, ``j < k``.

        ``list_name`` keeps a Verlet list under that name: the pairs within a reach of
        ``(1 + VERLET_SKIN) radius`` of the configuration it was built for, reused while
        no midpoint has moved by more than half the reach's margin (a pair within
        ``radius`` now was then within ``radius`` plus twice the largest move), so the
        answer is the same as a fresh search's; rebuilt when built for another radius.
        """
        X = np.ascontiguousarray(X)  # one compiled verlet_pairs for views and copies alike
        cached = self._verlet.get(list_name) if list_name is not None else None
        if cached is not None and cached[2] == min_arc and cached[1] == radius * (1.0 + VERLET_SKIN):
            mid_ref, reach, _, pairs = cached
            near, complete = verlet_pairs(X, mid_ref, reach, radius, pairs)
            if complete:
                return near
        mid = 0.5 * (X + np.roll(X, -1, axis=0))
        reach = radius * (1.0 + VERLET_SKIN) if list_name is not None else radius
        pairs = box_pairs(mid - 0.5 * reach, mid + 0.5 * reach, self.s_mid, self.ell, self.length, float(min_arc),
                          mid, float(reach))
        if list_name is None:
            return pairs
        self._verlet[list_name] = (mid.copy(), reach, min_arc, pairs)
        return verlet_pairs(X, mid, reach, radius, pairs)[0]  # nothing has moved: complete

    def partners(self, X: np.ndarray, reach: float, neighbours: int = 24) -> np.ndarray:
        """For every edge, its nearest genuine contact partner within ``reach`` (midpoint
        distance ``d``; genuine: more than ``3 d`` plus the exclusion apart along the ring,
        so not a neighbour on its own strand); pairs (m, 2), ``j < k``, unique."""
        mid = 0.5 * (X + np.roll(X, -1, axis=0))
        k = min(neighbours, self.N)
        dist, idx = cKDTree(mid).query(mid, k=k, distance_upper_bound=reach)
        j = np.repeat(np.arange(self.N), k).reshape(self.N, k)
        found = np.isfinite(dist)
        idx = np.where(found, idx, 0)
        ds = np.abs(self.s_mid[idx] - self.s_mid[j])
        arc = np.minimum(ds, self.length - ds)
        genuine = found & (arc > 3.0 * dist + self.exclusion + 0.5 * (self.ell[j] + self.ell[idx]))
        first = np.argmax(genuine, axis=1)
        has = genuine[np.arange(self.N), first]
        pairs = np.stack([np.arange(self.N)[has], idx[np.arange(self.N), first][has]], axis=1)
        pairs = np.unique(np.sort(pairs, axis=1), axis=0).astype(np.int64)
        return pairs[self.factors(pairs) > 0.0] if len(pairs) else np.zeros((0, 2), dtype=np.int64)

    def candidates(self, X: np.ndarray) -> np.ndarray:
        """Edge pairs ``(j, k)``, ``j < k``, with midpoints within :attr:`radius` and not
        neighbours along the ring; sorted."""
        return self._pairs_within(X, self.radius, self.exclusion, "candidates")

    def factors(self, pairs: np.ndarray) -> np.ndarray:
        """``f`` of each pair: 1 unless a pair closer than the barrier's reach in the
        deployed shape lies within a cell of it (cells of :data:`FACTOR_SPREAD` of arc
        length on both strands), then the smallest such factor; 0: left out."""
        f = np.ones(len(pairs))
        keys = self._spread_keys
        if len(keys) and len(pairs):
            key = self._cell_of(pairs[:, 0]) * self._cells + self._cell_of(pairs[:, 1])
            idx = np.minimum(np.searchsorted(keys, key), len(keys) - 1)
            hit = keys[idx] == key
            f[hit] = self._spread_factor[idx[hit]]
            f[f < DEPLOYED_FACTOR_MIN] = 0.0
        return f

    def values(self, X: np.ndarray, Q: np.ndarray, pairs: np.ndarray, factor: np.ndarray):
        """:func:`contact_values` with this model's parameters."""
        return contact_values(X, Q, pairs, factor, self.wdelta, self.wedge, self.prm, _PL)

    def assemble(self, X, Q, pairs, factor, free, dfix, grad, jtheta):
        """:func:`contact_assemble` with this model's parameters."""
        return contact_assemble(X, Q, pairs, factor, self.wdelta, self.wedge, self.prm, _PL, free, dfix, grad, jtheta)

    def gaps(self, X: np.ndarray, Q: np.ndarray, pairs: np.ndarray, factor: np.ndarray):
        """:func:`pair_gaps`: true relative gaps, out-of-plane share, closest parameters."""
        return pair_gaps(X, Q, pairs, factor, self.prm)

    def admissible_fraction(self, X0: np.ndarray, Q0: np.ndarray, X1: np.ndarray) -> float:
        """The largest fraction of the straight-line motion ``X0 -> X1`` (frames ``Q0`` at
        its start) that brings no pair closer than :func:`closing_fraction` allows: a pair
        outside the barrier may reach its edge, one inside it may close by half its gap."""
        move = float(np.max(np.linalg.norm(X1 - X0, axis=1)))
        if move == 0.0:
            return 1.0
        g = self.geometry
        reach = (1.0 + g.width) * g.largest + self.ell_max + 2.0 * move
        if reach <= self.radius:  # a short move (a Newton update): the candidates suffice
            pairs = self.candidates(X0)
        else:  # the pairs whose swept boxes come within the barrier's reach of each other
            pairs = self._swept_pairs(X0, X1, 0.5 * (1.0 + g.width) * g.largest)
        if not len(pairs):
            return 1.0
        return float(closing_fraction(X0, Q0, X1, pairs, self.factors(pairs), self.prm))

    def _swept_pairs(self, X0: np.ndarray, X1: np.ndarray, pad: float) -> np.ndarray:
        """Edge pairs (sorted, ``j < k``, not neighbours) whose boxes round the straight-line
        motion ``X0 -> X1``, each padded by ``pad``, overlap: every pair whose edges come
        within ``2 pad`` of each other somewhere along the motion (an edge stays in the box
        of its ends' start and end points)."""
        X0n, X1n = np.roll(X0, -1, axis=0), np.roll(X1, -1, axis=0)
        lo = np.minimum(np.minimum(X0, X0n), np.minimum(X1, X1n)) - pad
        hi = np.maximum(np.maximum(X0, X0n), np.maximum(X1, X1n)) + pad
        return box_pairs(lo, hi, self.s_mid, self.ell, self.length, float(self.exclusion), lo, 0.0)

    def crosses(self, X0: np.ndarray, X1: np.ndarray) -> bool:
        """Whether moving straight from ``X0`` to ``X1`` makes two strands pass through
        each other (their centrelines within 5 % of the in-plane contact distance)."""
        eps = CROSSING_FRACTION * self.geometry.smallest
        pairs = self._swept_pairs(X0, X1, 0.5 * eps)
        if not len(pairs):
            return False
        pairs = pairs[self.factors(pairs) > 0.0]
        return bool(motion_crosses(X0, X1, pairs, eps))
