"""The whole ring as a discrete rod, without symmetry assumptions (SPEC section 5).

Contract: turn any ring (single- or multi-layer, polygonal, circular or a general arc
chain) with its loading points and a section stiffness into the continuation problem
``R(u, theta) = grad_u E = 0`` with the exact sparse Hessian as Jacobian, where ``E`` is
the energy of :mod:`ringfold.der._kernels`, and rebuild nodes, frames and curvatures from
a solution. Normalized with ``R0`` and ``GJ``.

Discretization: ``N`` nodes on the deployed centreline (at every joint of the chain;
every loading point is the midpoint of an edge), one material frame (quaternion) per
edge. The deployed shape, with its natural curvatures taken from the discrete deployed
frames, has zero energy exactly. Prescribed: the frames of the loading edges, turned about
their tangents by ``sense * theta``, and the position of node 0 (next to the first
loading point) against rigid translation; the frames fix rigid rotation.

Loads as data (SPEC 8, :mod:`ringfold.loads`): with a load list the parameter ``theta``
is the load parameter ``lambda``; a :class:`~ringfold.loads.Rotation` prescribes the
quaternion of the edge centred at its arc length (turned by ``sense * rate * lambda``), a
:class:`~ringfold.loads.Displacement` the position of a node placed at its arc length
(``Xbar + amount * lambda * direction``). The rigid motions the loads leave free are
removed by gauge pins (:func:`_gauge_pins`: node 0's position first, as for the default
loading, then the position components with the longest lever), which hold only rigid
motions and so carry no force at an equilibrium. The default loading is the ring's
loading points as rotations of rate 1: the same mesh, DOFs and values as before.

The unknown order interleaves each node's position with its edge's quaternion, so the
Hessian is block-banded (plus the closing wrap-around).

Self-contact (``options.contact``, :mod:`ringfold.der.contact`) adds a barrier energy
between non-neighbouring edges. Its Hessian couples edges that are far apart along the
ring, so its sparsity pattern follows the configuration, and the LU of the continuation
engine (natural column order) would fill the band between them: with contact the problem
can renumber its edges (:meth:`DiscreteRingProblem.reorder`, reverse Cuthill-McKee on
the ring plus its near pairs) and asks for it, while it is being watched, by returning a
non-finite residual when an active contact couples edges far apart in the current
numbering (:attr:`DiscreteRingProblem.reorder_requested`); :mod:`ringfold.der.solve`
then restarts the path from its last point. While guarded, an evaluation whose straight
motion from the last accepted configuration would make strands pass through each other
returns a non-finite residual too, so the continuation retries a smaller step; the
motion is checked where the residual is below :data:`CROSSING_CHECK_RESIDUAL` (every
point the path keeps, and the Newton iterates close to one, not the far ones).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import scipy.sparse
import scipy.sparse.csgraph

from ..banded import CHOLESKY_LIMIT, bandwidth, folded_order, narrowest_order
from ..continuation import Evaluation
from ..geometry import Ring
from ..loads import Displacement, Rotation, check_loads, default_loads
from ..rest_shape import discrete_rest_curvatures
from ..rotations import (
    frames_from_quaternions,
    quaternion_from_frame,
    quaternion_product,
    times_e3_rotation,
)
from ..section import Section
from . import _kernels as K
from .contact import ContactGeometry, SelfContact
from .options import ContactOptions, DEROptions

__all__ = ["ContactReport", "DEROptions", "DiscreteRingProblem", "contact_geometry"]

#: Gauge stiffness per edge, in units of ``k_s l_j``. The bending and twisting energy is
#: homogeneous in the quaternion norms, so a residual norm error ``delta`` biases it by
#: ``~2 delta``; ``delta`` falls like ``1 / GAUGE_FACTOR`` (about 2e-5 at 1), while the
#: Jacobian's conditioning grows with it.
GAUGE_FACTOR = 10.0

#: Pairs within this distance (in R0, beyond the contact search radius) join the graph
#: that renumbers the edges, so that contacts about to close are already near each other.
REORDER_MARGIN = 0.01

#: Largest residual (max norm, normalized gradient) at which a guarded evaluation checks
#: that no strands passed through each other since the last accepted point: the
#: residual above which :mod:`ringfold.der.solve` drops a path point
#: (``RESIDUAL_LIMIT``), so that every kept point was checked.
CROSSING_CHECK_RESIDUAL = 1e-3

#: Start nodes, evenly spread along the ring, from which the renumbering tries
#: Cuthill-McKee (besides the nodes of the contact pairs).
ORDER_STARTS = 64

#: Active contact pairs whose blocks lie more than this many blocks apart in the
#: numbering (and further than every near pair when it was last renumbered, its
#: ``span``) ask for a renumbering: the
#: Hessian's band is then wider than the banded Cholesky factorisation takes
#: (:data:`ringfold.banded.CHOLESKY_LIMIT` unknowns, about ``(SPAN_LIMIT + 1) * 7``).
SPAN_LIMIT = 12

#: Active contact pairs that span a position of the numbering more than
#: ``2 * cutwidth + REORDER_SLACK`` times (``cutwidth`` that of the renumbering graph)
#: ask for a renumbering: the LU's fill grows with the square of that count.
REORDER_SLACK = 6


def contact_geometry(options: ContactOptions, section: Section, R0: float) -> ContactGeometry:
    """The normalized contact parameters: distances from the options or the section."""
    in_plane, out_of_plane = options.distance or (section.thickness, section.height)
    return ContactGeometry(in_plane / R0, out_of_plane / R0, options.barrier_width, options.force_scale)


class ContactReport(NamedTuple):
    """Contact state of one configuration (normalized with ``R0`` and ``GJ``).

    Attributes
    ----------
    active_pairs : (m, 2) ndarray of int
        Edge pairs with a nonzero contact energy (edge ``j`` runs from node ``j`` to ``j+1``).
    energy : float
        Contact energy ``E_c`` in ``GJ / R0``.
    forces : (N, 3) ndarray
        Contact force on every node, ``-dE_c / dx``, in ``GJ / R0^2``.
    pairs : (p, 2) ndarray of int
        Candidate pairs (within the search radius, not neighbours, not left out).
    gaps : (p,) ndarray
        True relative gaps ``|Delta| / (f D) - 1`` of the candidate pairs (segment closest
        points): 0 touching, negative overlapping.
    stacking : (p,) ndarray
        Out-of-plane share ``(n . e1)^2`` of each candidate's separation (1 stacked, 0 side
        by side).
    closest : (p, 2) ndarray
        Closest-point parameters along the two edges.
    """

    active_pairs: np.ndarray
    energy: float
    forces: np.ndarray
    pairs: np.ndarray
    gaps: np.ndarray
    stacking: np.ndarray
    closest: np.ndarray

    @property
    def min_gap(self) -> float:
        return float(np.min(self.gaps)) if len(self.gaps) else math.inf


def _mesh(ring: Ring, n_target: int, max_turning: float, edge_points=None,
          node_points=()) -> tuple[np.ndarray, list[int], list[int]]:
    """Node arc lengths (from the chain start, in [0, L)), the loading edges and nodes.

    Nodes sit on every joint of the chain and on every ``node_points`` arc length (m;
    displacement loads); each ``edge_points`` arc length (m; rotation loads, default the
    ring's loading points) is the midpoint of an edge (its two nodes at
    ``s_L -+ delta / 2``). Returns the node arc lengths, rolled so that node 0 is the
    first node before the first edge point (without edge points: the node at the first
    node point), the index of the edge centred at each edge point and the index of the
    node at each node point.
    """
    L = ring.length
    loads = [lp.s % L for lp in ring.loading_points] if edge_points is None else [s % L for s in edge_points]
    node_points = [s % L for s in node_points]
    joints = np.concatenate([[0.0], np.cumsum([seg.length for seg in ring.segments])[:-1], node_points])
    breaks = np.unique(np.round(np.concatenate([joints, loads]) / L, 12)) * L
    breaks = breaks[breaks < L * (1 - 1e-12)]
    is_load = np.array([bool(loads) and np.min(np.abs(((b - np.array(loads)) + 0.5 * L) % L - 0.5 * L)) < 1e-9 * L
                        for b in breaks], dtype=bool)
    pieces_len = np.diff(np.append(breaks, L))
    mids = breaks + 0.5 * pieces_len
    kappa = ring.natural_curvature(mids)
    turn = np.abs(kappa * pieces_len)

    nb = len(breaks)
    end_load = np.roll(is_load, -1)
    touches = is_load | end_load

    def count(h):
        return np.maximum(1, np.maximum(np.ceil(pieces_len / h), np.ceil(turn / max_turning))).astype(int)

    def produced(n):
        m = np.maximum(1, n - touches)
        return int(np.sum(m + end_load))

    lo, hi = 1e-6 * L, L
    for _ in range(60):  # bisection on the spacing to meet the node target
        h = math.sqrt(lo * hi)
        if produced(count(h)) >= n_target:
            lo = h
        else:
            hi = h
    n_per = count(lo)  # at least the target number of nodes
    delta = {}
    for k in range(nb):
        if is_load[k]:
            # the centred edge takes the finer of the two neighbouring spacings
            before = pieces_len[k - 1] / n_per[k - 1]
            after = pieces_len[k] / n_per[k]
            delta[k] = min(before, after)
    nodes = []
    for k in range(nb):
        a = breaks[k]
        Lp = pieces_len[k]
        start = 0.5 * delta[k] if is_load[k] else 0.0
        end_idx = (k + 1) % nb
        end = Lp - 0.5 * delta[end_idx] if is_load[end_idx] else Lp
        m = max(1, n_per[k] - (1 if (is_load[k] or is_load[end_idx]) else 0))
        inner = np.linspace(start, end, m + 1)
        if not is_load[end_idx]:
            inner = inner[:-1]  # the end joint is the next piece's first node
        nodes.append(a + inner)
    s_nodes = np.sort(np.concatenate(nodes) % L)
    if loads:
        first = loads[0]
        # node 0 sits just before the first loading point (s = s_A - delta / 2)
        k0 = int(np.argmin(np.abs(((s_nodes - first) + 0.5 * L) % L - 0.5 * L
                                  + 0.5 * delta[int(np.flatnonzero(is_load)[0])])))
    else:  # node 0 at the first node point
        k0 = int(np.argmin(np.abs(((s_nodes - node_points[0]) + 0.5 * L) % L - 0.5 * L)))
    s_nodes = np.roll(s_nodes, -k0)
    loading_edges = []
    for sl in loads:
        # the edge whose midpoint is the loading point
        nxt = np.roll(s_nodes, -1)
        mid = (s_nodes + ((nxt - s_nodes) % L) / 2) % L
        loading_edges.append(int(np.argmin(np.abs(((mid - sl) + 0.5 * L) % L - 0.5 * L))))
    loading_nodes = []
    for sn in node_points:
        gap = np.abs(((s_nodes - sn) + 0.5 * L) % L - 0.5 * L)
        k = int(np.argmin(gap))
        if gap[k] > 1e-9 * L:  # pragma: no cover - every node point is a break of the mesh
            raise RuntimeError(f"no node at the displacement point s = {sn:.6g} m")
        loading_nodes.append(k)
    return s_nodes, loading_edges, loading_nodes


def _displaced_components(load: Displacement) -> np.ndarray:
    """The position components a displacement prescribes: all three, or with
    ``free_across`` the one axis it moves along (the others stay free: the point slides)."""
    if load.free_across:
        return np.flatnonzero(np.array(load.direction) != 0.0)
    return np.arange(3)


def _rigid_motions(X: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """The six rigid motions of the configuration ``(X, Q)`` as columns of a ``(7 N, 6)``
    matrix: three translations (positions move, frames do not) and three rotations about
    the axes ``E1, E2, E3`` through the origin (``dx = w x X``, ``dq = (0, w) q / 2``: a
    spatial rotation multiplies the quaternion from the left)."""
    N = len(X)
    R = np.zeros((N, K.BLOCK, 6))
    for k in range(3):
        R[:, k, k] = 1.0
        w = np.zeros(3)
        w[k] = 1.0
        R[:, :3, 3 + k] = np.cross(w, X)
        R[:, 3:, 3 + k] = 0.5 * quaternion_product(np.broadcast_to(np.append(0.0, w), (N, 4)), Q)
    return R.reshape(K.BLOCK * N, 6)


#: Singular values below this fraction of the largest count as zero when the gauge pins
#: are chosen (the rigid motions are O(1) in R0 units; a lost motion is ~1e-16).
GAUGE_RANK_TOL = 1e-8


def _gauge_pins(X: np.ndarray, Q: np.ndarray, prescribed: np.ndarray) -> np.ndarray:
    """Position DOFs to pin so that, with the ``prescribed`` DOFs, no rigid motion is left.

    The rigid motions that leave every prescribed DOF unchanged are the null space of
    their rows of :func:`_rigid_motions`. Node 0's position is pinned first (as the
    default loading always did: its two loading frames hold the rotations), component by
    component while a component still holds a rigid motion; then, while motions are left,
    the position DOF that moves the remaining ones most (the longest lever). The pins
    hold exactly as many DOFs as there are rigid motions left, each moved by one of
    them, so at an equilibrium their reactions vanish (the energy does not change along
    a rigid motion): the tests check that.
    """
    R = _rigid_motions(X, Q)

    def left(rows: np.ndarray) -> np.ndarray:
        if not len(rows):
            return np.eye(6)
        _, sv, vt = np.linalg.svd(R[rows], full_matrices=True)
        rank = int(np.sum(sv > GAUGE_RANK_TOL * max(float(sv[0]), 1.0)))
        return vt[rank:].T

    rows = np.array(sorted(set(prescribed.tolist())), dtype=np.int64)
    basis = left(rows)
    pins: list[int] = []
    for k in range(3):
        if basis.shape[1] == 0:
            break
        if k in rows:
            continue
        if np.linalg.norm(R[k] @ basis) > GAUGE_RANK_TOL:
            pins.append(k)
            basis = left(np.append(rows, pins))
    positions = np.flatnonzero(np.arange(R.shape[0]) % K.BLOCK < 3)
    while basis.shape[1] > 0:
        taken = set(rows.tolist()) | set(pins)
        cand = np.array([c for c in positions if c not in taken])
        reach = np.linalg.norm(R[cand] @ basis, axis=1)
        pins.append(int(cand[int(np.argmax(reach))]))
        basis = left(np.append(rows, pins))
    return np.array(sorted(pins), dtype=np.int64)


class DiscreteRingProblem:
    """The full-ring discrete rod as a continuation problem in ``theta``.

    Parameters
    ----------
    ring
        Any ring; its ``loading_points`` say where and in which sense ``theta`` acts.
    alpha, beta
        ``EI1 / GJ`` and ``EI2 / GJ``.
    stretch_stiffness
        ``EA R0^2 / GJ``.
    options
        :class:`DEROptions`.
    section
        The section whose ``(t, h)`` are the default contact distances (only used with
        ``options.contact``; default: the default specimen's).
    """

    def __init__(self, ring: Ring, alpha: float, beta: float, stretch_stiffness: float,
                 options: DEROptions = DEROptions(), section: Section | None = None, loads=None):
        self.ring = ring
        self.options = options
        self.alpha, self.beta = float(alpha), float(beta)
        R0 = ring.R0
        L = ring.length
        self.loads = default_loads(ring) if loads is None else check_loads(loads)
        rotations = [ld for ld in self.loads if isinstance(ld, Rotation)]
        displacements = [ld for ld in self.loads if isinstance(ld, Displacement)]
        # the default loading keeps the ring's own arc lengths (m), so its mesh is the one it always was
        edge_points = None if loads is None else [ld.s * L for ld in rotations]
        s_nodes, loading_edges, loading_nodes = _mesh(ring, options.node_count(ring), options.max_edge_turning,
                                                      edge_points, [ld.s * L for ld in displacements])
        N = len(s_nodes)
        self.N = N
        self.s_nodes = s_nodes  # m, from the chain start
        X = ring.positions(s_nodes) / R0
        chords = np.roll(X, -1, axis=0) - X
        ell = np.linalg.norm(chords, axis=1)
        d3 = chords / ell[:, None]
        up = np.array([1.0, 0.0, 0.0])
        d1 = up - (d3 @ up)[:, None] * d3
        d1 /= np.linalg.norm(d1, axis=1)[:, None]
        d2 = np.cross(d3, d1)
        Qbar = quaternion_from_frame(np.stack([d1, d2, d3], axis=2))
        for j in range(1, N):  # continuous sign along the chain
            if Qbar[j] @ Qbar[j - 1] < 0:
                Qbar[j] = -Qbar[j]
        wrap = np.ones(N)
        if Qbar[N - 1] @ Qbar[0] < 0:  # odd number of turns: the chain returns as -q
            wrap[0] = -1.0
        self.wrap = wrap
        self.ell = ell
        self.lvor = 0.5 * (ell + np.roll(ell, 1))
        self.Xbar, self.Qbar = X, Qbar
        self._deployed_z = np.concatenate([X, Qbar], axis=1).reshape(-1)  # the deployed DOFs, node by node
        if ring.stress_free:
            Kbar = K.vertex_curvatures(Qbar, wrap)
        else:  # prestressed or resting in 3D: the natural curvatures come from the strip's rest shape
            Kbar = discrete_rest_curvatures(ring, s_nodes)
        if options.perturbation:
            Kbar = Kbar.copy()
            Kbar[:, 0] += options.perturbation * self.lvor * np.sin(2 * math.pi * s_nodes / ring.length + 0.25 * math.pi)
        self.Kbar = Kbar
        self.stiff = np.array([self.alpha, self.beta, 1.0])
        self.k_s = float(stretch_stiffness)
        self.k_n = GAUGE_FACTOR * self.k_s * ell
        self.loading_edges = loading_edges  # one per rotation load, in their order
        self.loading_nodes = loading_nodes  # one per displacement load, in their order
        self.senses = [ld.sense for ld in rotations]
        # where each load acts, in the order of self.loads: its edge (rotation) or its node (displacement)
        edges, nodes = iter(loading_edges), iter(loading_nodes)
        self._load_sites = [next(edges) if isinstance(ld, Rotation) else next(nodes) for ld in self.loads]
        # prescribed DOFs: the rotation edges' quaternions, the displaced nodes' positions, and the gauge pins
        fixed = []
        for ld, site in zip(self.loads, self._load_sites):
            fixed += ([K.BLOCK * site + 3 + k for k in range(4)] if isinstance(ld, Rotation)
                      else [K.BLOCK * site + k for k in _displaced_components(ld)])
        self.gauge_dofs = _gauge_pins(X, Qbar, np.array(fixed, dtype=np.int64))
        self.fixed = np.array(sorted(fixed + list(self.gauge_dofs)))
        free = np.ones(K.BLOCK * N, dtype=bool)
        free[self.fixed] = False
        self.free_dofs = np.flatnonzero(free)
        self.free_index = np.full(K.BLOCK * N, -1, dtype=np.int64)
        self.free_index[self.free_dofs] = np.arange(len(self.free_dofs))
        self.size = len(self.free_dofs)
        cap = K.HESS_PER_EDGE * N
        self._rows = np.empty(cap, dtype=np.int64)
        self._cols = np.empty(cap, dtype=np.int64)
        self._vals = np.empty(cap)
        self._grad = np.empty(K.BLOCK * N)
        self._jt = np.empty(self.size)
        self._en = np.empty(4)
        self.ring_length_bar = float(ell.sum())
        self._canonical_dofs = self.free_dofs.copy()
        self._block_pos = np.arange(N)
        self._natural = True
        self.bandwidth = 1
        self.cutwidth = 0
        self.span = 0
        self.contact: SelfContact | None = None
        self.guard = False
        self.pressed_at: float | None = None  # strands pressed together refused since the last accepted point
        self.watch = False
        self.reorder_requested = False
        self._ref_X: np.ndarray | None = None
        self._last_X: np.ndarray | None = None
        self._contact_energy = 0.0
        self._contact_active = np.zeros((0, 2), dtype=np.int64)
        self._contact_factor = np.zeros(0)
        self._contact_forces = np.zeros((N, 3))
        self._union = None  # the Hessian's pattern with the active pairs' (see _plus_contact)
        if options.contact is not None:
            geometry = contact_geometry(options.contact, section or Section(), R0)
            self.contact = SelfContact(geometry, ell, X, Qbar, options.max_edge_turning)
            self._ref_X = X.copy()
            if len(self._reorder_pairs(X)):  # layers in reach from the start: interleave them
                self.reorder(self.deployed_guess(), 0.0)

    # --- prescribed values ----------------------------------------------------------
    def prescribed(self, theta: float):
        """Full vector with the prescribed values at ``theta`` (the load parameter
        ``lambda``; the bending angle for the default loading), its first and second
        derivatives in it (zero away from the loads; the gauge pins hold their deployed
        values)."""
        cached = getattr(self, "_prescribed_cache", None)
        if cached is not None and cached[0] == theta:
            return cached[1].copy(), cached[2], cached[3]
        z = np.zeros(K.BLOCK * self.N)
        dz = np.zeros_like(z)
        d2z = np.zeros_like(z)
        z[self.gauge_dofs] = self._deployed_z[self.gauge_dofs]
        for ld, site in zip(self.loads, self._load_sites):
            if isinstance(ld, Rotation):
                e, sense, rate = site, ld.sense, ld.rate
                half = 0.5 * sense * (rate * theta)
                c, s_ = math.cos(half), math.sin(half)
                sl = slice(K.BLOCK * e + 3, K.BLOCK * e + 7)
                # q_L = qbar (c, 0, 0, s): a turn by sense * rate * lambda about the body tangent e3
                z[sl] = times_e3_rotation(self.Qbar[e], c, s_)
                dz[sl] = rate * (0.5 * sense * times_e3_rotation(self.Qbar[e], -s_, c))
                d2z[sl] = -0.25 * rate * rate * z[sl]
            else:  # the prescribed components of the node's position (all three, or the one along an axis)
                k = _displaced_components(ld)
                d = np.array(ld.direction)[k]
                z[K.BLOCK * site + k] = self.Xbar[site, k] + (ld.amount * theta) * d
                dz[K.BLOCK * site + k] = ld.amount * d
        self._prescribed_cache = (theta, z.copy(), dz, d2z)
        return z, dz, d2z

    def prescribed_values(self, theta: float) -> np.ndarray:
        """Each load's prescribed value at ``lambda = theta``: ``rate * lambda`` (rad) for a
        rotation, ``amount * lambda`` (``R0``) for a displacement (see :mod:`ringfold.loads`)."""
        return np.array([ld.rate * theta for ld in self.loads])

    def last_reactions(self, theta: float) -> np.ndarray:
        """Each load's work-conjugate reaction from the last evaluation (at ``theta``).

        Rotation: the couple about the tangent in the load's sense, ``dU_bar/dphi``
        (``phi`` the turn in that sense), ``M R0 / GJ``; displacement: the force along its
        direction, ``dU_bar/d(delta / R0)``, ``F R0^2 / GJ``. Computed from the gradient
        at the prescribed DOFs, so a load of rate 0 (a clamp, a pin) has one too.
        """
        g = self._grad
        out = []
        for ld, site in zip(self.loads, self._load_sites):
            if isinstance(ld, Rotation):
                half = 0.5 * ld.sense * (ld.rate * theta)
                sl = slice(K.BLOCK * site + 3, K.BLOCK * site + 7)
                dq = 0.5 * ld.sense * times_e3_rotation(self.Qbar[site], -math.sin(half), math.cos(half))
                out.append(float(g[sl] @ dq))
            else:
                k = _displaced_components(ld)
                out.append(float(g[K.BLOCK * site + k] @ np.array(ld.direction)[k]))
        return np.array(out)

    def last_gauge_reaction(self) -> float:
        """The largest reaction ``|dU_bar/dz|`` at the gauge pins in the last evaluation
        (``GJ / R0^2``); zero at an equilibrium up to round-off, since the pins only hold
        rigid motions, which change no energy."""
        return float(np.max(np.abs(self._grad[self.gauge_dofs]))) if len(self.gauge_dofs) else 0.0

    def full_vector(self, u: np.ndarray, theta: float) -> np.ndarray:
        z, _, _ = self.prescribed(theta)
        z[self.free_dofs] = u
        return z

    def deployed_guess(self) -> np.ndarray:
        return self._deployed_z[self.free_dofs].copy()

    def _centreline(self, u: np.ndarray, theta: float) -> tuple[np.ndarray, np.ndarray]:
        """Node positions (N, 3) and edge quaternions (N, 4) at ``(u, theta)``, contiguous
        (as the compiled kernels take them)."""
        Z = self.full_vector(u, theta).reshape(self.N, K.BLOCK)
        return np.ascontiguousarray(Z[:, :3]), np.ascontiguousarray(Z[:, 3:])

    # --- continuation protocol ------------------------------------------------------
    def evaluate(self, u: np.ndarray, theta: float) -> Evaluation:
        """Gradient (residual), sparse Hessian, ``dR/dtheta`` and ``[M_bar, U_bar]``.

        ``M_bar`` is the mean of the loading points' ``M_bar_L``, each half the twisting
        couple applied there (``dU/dtheta = 2 sum_L M_bar_L``; 4 M_bar for two points).
        For a load list of ``n`` loads it is ``dU_bar/dlambda / (2 n)``, the same
        expression (each load's reaction is in :meth:`last_reactions`).
        """
        z, dz, d2z = self.prescribed(theta)
        z[self.free_dofs] = u
        Z = z.reshape(self.N, K.BLOCK)
        X = np.ascontiguousarray(Z[:, :3])
        Q = np.ascontiguousarray(Z[:, 3:])
        pattern = getattr(self, "_pattern", None)
        if pattern is None:  # COO triplets, from which the pattern is analysed once
            nnz, quad = K.assemble(X, Q, self.Kbar, self.wrap, 1.0 / self.lvor, self.stiff, self.ell, self.k_s,
                                   self.k_n, self.free_index, dz, self._rows, self._cols, self._vals, self._grad,
                                   self._jt, self._en, False)
            J = self._to_csc(nnz)
        else:  # summed straight into the values of the known pattern
            data = np.zeros(pattern[4])
            nnz, quad = K.assemble(X, Q, self.Kbar, self.wrap, 1.0 / self.lvor, self.stiff, self.ell, self.k_s,
                                   self.k_n, self.free_index, dz, pattern[1], self._cols, data, self._grad,
                                   self._jt, self._en, True)
            if nnz != pattern[0]:  # pragma: no cover - the free set changed without resetting the pattern
                raise RuntimeError(f"Hessian pattern of {pattern[0]} entries used for {nnz}")
            J = None  # built below, with the contact Hessian where there is one
        U_contact = 0.0
        if self.contact is not None:
            terms = self._contact_terms(X, Q, dz)
            if terms is None:  # strands through each other or a renumbering asked for: not a usable point
                nan = np.full(self.size, np.nan)
                J = self._csc(data) if J is None else J
                return Evaluation(nan, J, nan, np.full(2, np.nan), np.full((2, self.size), np.nan), np.full(2, np.nan))
            U_contact, coo, quad_c = terms
            quad += quad_c
            if coo is not None:
                vals, (rows, cols) = coo
                J = self._plus_contact(data if J is None else J.data, vals, rows, cols)
        if J is None:
            J = self._csc(data)
        g = self._grad
        residual = g[self.free_dofs].copy()
        if (self.contact is not None and self.guard and self._ref_X is not None
                and float(np.max(np.abs(residual))) <= CROSSING_CHECK_RESIDUAL and self.contact.crosses(self._ref_X, X)):
            nan = np.full(self.size, np.nan)  # strands passed through each other since the last accepted point
            return Evaluation(nan, J, nan, np.full(2, np.nan), np.full((2, self.size), np.nan), np.full(2, np.nan))
        if (self.contact is not None and self.guard and len(self._contact_active)
                and float(np.max(np.abs(residual))) <= CROSSING_CHECK_RESIDUAL and self._pressed_inside(X, Q)):
            self.pressed_at = theta  # strands held closer than their contact distance: not a physical point
            nan = np.full(self.size, np.nan)
            return Evaluation(nan, J, nan, np.full(2, np.nan), np.full((2, self.size), np.nan), np.full(2, np.nan))
        npts = len(self.loads)
        work = float(g @ dz)  # dU/dtheta = sum_L g_L . dq_L/dtheta
        M = work / (2.0 * npts)
        U = float(self._en[0] + self._en[1] + self._en[2]) + U_contact
        jt = self._jt.copy()
        dM_du = jt / (2.0 * npts)
        dM_dth = (quad + float(g @ d2z)) / (2.0 * npts)
        obs = np.array([M, U])
        obs_x = np.vstack([dM_du, residual])
        obs_l = np.array([dM_dth, work])
        return Evaluation(residual, J, jt, obs, obs_x, obs_l)

    # --- contact ---------------------------------------------------------------------
    def _contact_terms(self, X: np.ndarray, Q: np.ndarray, dz: np.ndarray):
        """Add the contact gradient to ``self._grad`` and ``self._jt``; return
        ``(energy, (vals, (rows, cols)) or None, quad)``, or ``None`` when the evaluation
        must fail (a contact through the centrelines, or a renumbering asked for while
        watched)."""
        if self.watch and self.reorder_requested:
            return None
        c = self.contact
        pairs = c.candidates(X)
        factor = c.factors(pairs)
        _, active, invalid, _ = c.values(X, Q, pairs, factor)
        if invalid.any():
            return None
        act = pairs[active]
        if self.watch and len(act) and (self._cutwidth(act) > 2 * self.cutwidth + REORDER_SLACK
                                        or self._too_spread(act)):
            self.reorder_requested = True
            return None
        self._last_X = X.copy()
        self._contact_active = act
        self._contact_factor = factor[active]
        if not len(act):
            self._contact_energy = 0.0
            self._contact_forces = np.zeros((self.N, 3))
            return 0.0, None, 0.0
        energy, rows, cols, vals, nnz, quad, forces = c.assemble(X, Q, act, factor[active], self.free_index, dz,
                                                                 self._grad, self._jt)
        self._contact_energy = float(energy)
        self._contact_forces = forces
        coo = (vals[:nnz], (rows[:nnz], cols[:nnz])) if nnz else None
        return float(energy), coo, float(quad)

    def _plus_contact(self, elastic_values: np.ndarray, vals: np.ndarray, rows: np.ndarray, cols: np.ndarray):
        """The CSC Hessian: the ring's, given by its values ``elastic_values`` on the
        analysed pattern (see :meth:`_to_csc`), plus the contact Hessian's free-free
        triplets ``(vals, rows, cols)``, on the union of the two patterns.

        The triplets of one set of active pairs come in the same order at every evaluation
        (zeros are kept), so the union pattern, its band and the maps of the ring's values
        and of the triplets into it are analysed once per active set and numbering; an
        evaluation then costs one ``bincount``.
        """
        n = self.size
        cached = self._union
        if (cached is None or cached[0] is not self._pattern or len(cached[1]) != len(rows)
                or not np.array_equal(cached[2], self._contact_active)):
            _, _, indices, indptr, _, band_order, _ = self._pattern
            extra, inverse = np.unique(cols * n + rows, return_inverse=True)  # sorted: CSC order
            u_indptr, u_indices, elastic_map, extra_map = K.union_pattern(indptr, indices, extra // n, extra % n)
            position = np.arange(n, dtype=np.int64)
            if band_order is not None:
                position[band_order] = np.arange(n, dtype=np.int64)
            width = bandwidth(u_indptr, u_indices, position)
            cached = (self._pattern, extra_map[inverse.ravel()], self._contact_active.copy(), elastic_map, u_indices,
                      u_indptr, band_order, width)
            self._union = cached
        _, to_union, _, elastic_map, indices, indptr, band_order, width = cached
        data = K.sum_into_union(to_union, vals, elastic_map, elastic_values, len(indices))
        S = scipy.sparse.csc_matrix((data, indices.copy(), indptr.copy()), shape=(n, n))
        if band_order is not None:  # the banded LU checks whether contact keeps it narrow
            S.band_order = band_order
        S.band_width = width
        S.band_symmetric = True  # the contact energy's Hessian is symmetric too
        return S

    def corner_explained(self, u0: np.ndarray, theta0: float, u1: np.ndarray, theta1: float) -> bool:
        """Whether a pair of strands entered the contact barrier between two converged points
        (the continuation's ``corner_explained``: the path of a hard contact has a corner at
        its onset, which the barrier rounds over about 1e-4 of arc length; halving the step
        down to that took 5-15 converged correctors per onset). Only pairs at their full
        contact distance count: those in reach in the deployed shape (a coiled ring's
        layers, their distance reduced) sit at the barrier's edge from the start, and their
        entering it is no onset."""
        if self.contact is None:
            return False

        def active(u, theta):  # keys j N + k of the active pairs at full distance, sorted
            X, Q = self._centreline(u, theta)
            pairs = self.contact.candidates(X)
            factor = self.contact.factors(pairs)
            _, on, _, _ = self.contact.values(X, Q, pairs, factor)
            return (pairs[:, 0] * self.N + pairs[:, 1])[on & (factor == 1.0)]

        return len(np.setdiff1d(active(u1, theta1), active(u0, theta0), assume_unique=True)) > 0

    def restart_requested(self) -> bool:
        """Whether a failed step asked for the edges to be renumbered while watched: the
        continuation then ends the piece at once (its status ``STEP_TOO_SMALL``) instead of
        halving the step down to its minimum, and :mod:`ringfold.der.solve` renumbers."""
        return self.watch and self.reorder_requested

    def admissible_fraction(self, u: np.ndarray, theta: float, du: np.ndarray, dtheta: float) -> float:
        """The largest fraction of the update ``(du, dtheta)`` from ``(u, theta)`` after which
        no pair of strands has closed further than the contact's conservative advancement
        allows (:meth:`ringfold.der.contact.SelfContact.admissible_fraction`); 1 without
        contact or while unguarded. The continuation scales its predictor and Newton
        updates with it, so that neither jumps through the barrier into a strand. Where the
        prescribed positions' own motion is what closes the pair (a displacement load
        pushing a strand into another), the refusal is recorded (:attr:`pressed_at`) for
        the path's final message, as that of a point pressed inside the contact distance."""
        if self.contact is None or not self.guard:
            return 1.0
        Z0 = self.full_vector(u, theta).reshape(self.N, K.BLOCK)
        X0, Q0 = np.ascontiguousarray(Z0[:, :3]), np.ascontiguousarray(Z0[:, 3:])
        Z1 = self.full_vector(u + du, theta + dtheta).reshape(self.N, K.BLOCK)
        fraction = self.contact.admissible_fraction(X0, Q0, np.ascontiguousarray(Z1[:, :3]))
        if fraction < 1.0 and dtheta != 0.0:
            # does the loading's own motion (prescribed positions) press strands together?
            X_load = np.ascontiguousarray(self.full_vector(u, theta + dtheta).reshape(self.N, K.BLOCK)[:, :3])
            if not np.array_equal(X_load, X0) and self.contact.admissible_fraction(X0, Q0, X_load) < 1.0:
                self.pressed_at = theta
        return fraction

    def _pressed_inside(self, X: np.ndarray, Q: np.ndarray) -> bool:
        """Whether an active pair is closer than its contact distance (true gap below 0):
        the barrier's finite extension carrying a load no contact can, such as a prescribed
        displacement that pushes a strand into another."""
        factor = self._contact_factor  # the active pairs' factors from this evaluation's contact terms
        gaps = self.contact.gaps(X, Q, self._contact_active, factor)[0]
        return bool(np.any(gaps[factor > 0.0] < 0.0))

    @property
    def contact_active(self) -> int:
        """Number of contact pairs with a nonzero energy at the last evaluation."""
        return len(self._contact_active) if self.contact is not None else 0

    def _cutwidth(self, pairs: np.ndarray) -> int:
        """Largest number of pairs whose blocks span one position of the current numbering
        (each pair from its lowest to its highest block)."""
        N = self.N
        blocks = np.stack([pairs[:, 0], (pairs[:, 0] + 1) % N, pairs[:, 1], (pairs[:, 1] + 1) % N], axis=1)
        pos = self._block_pos[blocks]
        lo, hi = pos.min(axis=1), pos.max(axis=1)
        count = np.bincount(lo + 1, minlength=N + 1) - np.bincount(hi, minlength=N + 1)
        return int(np.cumsum(count).max())

    def needs_renumbering(self) -> bool:
        """Whether the active pairs of the last evaluation lie further apart in the current
        numbering than the banded factorisation serves (see :data:`SPAN_LIMIT`), or made
        its Hessian's band wider than a banded Cholesky takes
        (:data:`ringfold.banded.CHOLESKY_LIMIT`)."""
        if not len(self._contact_active):
            return False
        wide = self._union is not None and max(self._union[-1]) > CHOLESKY_LIMIT  # the last Hessian's band
        return self._too_spread(self._contact_active) or wide

    def _too_spread(self, pairs: np.ndarray) -> bool:
        return self._span(pairs) > max(SPAN_LIMIT, self.span + 1)

    def _span(self, pairs: np.ndarray) -> int:
        """Largest distance, in blocks of the numbering the factorisation sees (the natural
        numbering folded, :func:`ringfold.banded.folded_order`), between two of the four
        blocks of one pair."""
        N = self.N
        blocks = np.stack([pairs[:, 0], (pairs[:, 0] + 1) % N, pairs[:, 1], (pairs[:, 1] + 1) % N], axis=1)
        if self._natural:
            if getattr(self, "_folded_pos", None) is None:
                self._folded_pos = np.empty(N, dtype=np.int64)
                self._folded_pos[folded_order(N)] = np.arange(N)
            pos = self._folded_pos[blocks]
        else:
            pos = self._block_pos[blocks]
        return int((pos.max(axis=1) - pos.min(axis=1)).max())

    def _reorder_pairs(self, X: np.ndarray, margin: float = 1.0) -> np.ndarray:
        """The pairs of the renumbering graph: every edge's nearest genuine contact partner
        within the contact reach plus ``margin`` times :data:`REORDER_MARGIN`."""
        c = self.contact
        reach = (1.0 + c.geometry.width) * c.geometry.largest + c.ell_max + margin * REORDER_MARGIN
        return c.partners(X, reach)

    def accept(self) -> None:
        """The last evaluated configuration is an accepted path point: the reference of the
        crossing check from now on; a refusal of strands pressed together before it no
        longer explains a failure after it."""
        if self._last_X is not None:
            self._ref_X = self._last_X.copy()
        self.pressed_at = None

    def reset_reference(self, u: np.ndarray, theta: float) -> None:
        """Make the configuration ``(u, theta)`` the reference of the crossing check."""
        self._ref_X = self.full_vector(u, theta).reshape(self.N, K.BLOCK)[:, :3].copy()
        self._last_X = self._ref_X.copy()

    def reorder(self, u: np.ndarray, theta: float, margin: float = 1.0) -> np.ndarray:
        """Renumber the edges for the configuration ``(u, theta)`` and return ``u`` in the
        new numbering (``margin`` scales :data:`REORDER_MARGIN`).

        Reverse Cuthill-McKee on the graph of the ring's neighbours plus the pairs of
        :meth:`_reorder_pairs`: strands in contact end up close in the numbering, so the
        LU's fill stays within a band a few strands wide. Started from scipy's
        pseudo-peripheral node and from :data:`ORDER_STARTS` nodes along the ring and as
        many nodes of the pairs (:func:`ringfold.banded.narrowest_order`), the numbering
        narrowest for the blocks that every candidate pair couples is kept: the straight
        hexagon's pressed corners, at 240 nodes, then give a Hessian band of 38 and 51
        instead of 54 and 69 (48 and 90 instead of 62 and 93 at 960).
        """
        canonical = self.to_canonical(u)
        X = self.full_vector(u, theta).reshape(self.N, K.BLOCK)[:, :3]
        N = self.N
        ring_j = np.arange(N)
        a = [ring_j, (ring_j + 1) % N]
        pairs = self._reorder_pairs(X, margin) if self.contact is not None else np.zeros((0, 2), dtype=np.int64)
        rows = [a[0]]
        cols = [a[1]]
        for dj in (0, 1):
            for dk in (0, 1):
                rows.append((pairs[:, 0] + dj) % N)
                cols.append((pairs[:, 1] + dk) % N)
        r = np.concatenate(rows)
        c = np.concatenate(cols)
        graph = scipy.sparse.coo_matrix((np.ones(len(r)), (r, c)), shape=(N, N)).tocsr()
        graph = (graph + graph.T).tocsr()
        order = scipy.sparse.csgraph.reverse_cuthill_mckee(graph, symmetric_mode=True).astype(np.int64)
        if self.contact is not None:  # the reference: every candidate pair of this configuration
            near = self.contact.candidates(X)
            near = near[self.contact.factors(near) > 0.0]
        if len(pairs):
            # the band that counts: the blocks every candidate pair couples, besides the ring's
            rn = np.concatenate([a[0]] + [(near[:, 0] + dj) % N for dj in (0, 1) for _ in (0, 1)])
            cn = np.concatenate([a[1]] + [(near[:, 1] + dk) % N for _ in (0, 1) for dk in (0, 1)])
            couplings = scipy.sparse.coo_matrix((np.ones(len(rn)), (rn, cn)), shape=(N, N)).tocsr()
            couplings = (couplings.indptr, couplings.indices)
            pos = np.empty(N, dtype=np.int64)
            pos[order] = np.arange(N)
            touching = np.unique(pairs)
            touching = touching[np.linspace(0, len(touching) - 1, min(len(touching), ORDER_STARTS)).astype(np.int64)]
            starts = np.unique(np.concatenate([np.arange(0, N, max(1, N // ORDER_STARTS)), touching]))
            other, band = narrowest_order(graph.indptr, graph.indices, starts, couplings)
            if band < max(bandwidth(*couplings, pos)):
                order = other
        self._set_block_order(order)
        pos = self._block_pos
        self.bandwidth = int(max(np.abs(pos[r] - pos[c]).max(), 1))
        if self.contact is not None:
            self.cutwidth = self._cutwidth(near) if len(near) else 0
            self.span = self._span(near) if len(near) else 0
        self.reorder_requested = False
        return self.from_canonical(canonical)

    def _set_block_order(self, order: np.ndarray) -> None:
        free = self.free_index >= 0
        dofs = (K.BLOCK * order[:, None] + np.arange(K.BLOCK)).ravel()
        dofs = dofs[free[dofs]]
        self.free_dofs = dofs
        self.free_index = np.full(K.BLOCK * self.N, -1, dtype=np.int64)
        self.free_index[dofs] = np.arange(len(dofs))
        self._block_pos = np.empty(self.N, dtype=np.int64)
        self._block_pos[order] = np.arange(self.N)
        self._natural = bool(np.all(order == np.arange(self.N)))
        self._pattern = None

    def natural_ordering(self) -> None:
        """Back to the natural numbering (free DOFs in increasing order)."""
        self._set_block_order(np.arange(self.N))
        self.bandwidth = 1
        self.cutwidth = 0
        self.span = 0

    @property
    def canonical_dofs(self) -> np.ndarray:
        """The free DOFs in the natural numbering (increasing)."""
        return self._canonical_dofs

    def to_canonical(self, u: np.ndarray) -> np.ndarray:
        """``u`` (current numbering) in the natural numbering (free DOFs in increasing order)."""
        z = np.zeros(K.BLOCK * self.N)
        z[self.free_dofs] = u
        return z[self._canonical_dofs]

    def from_canonical(self, u: np.ndarray) -> np.ndarray:
        """``u`` given in the natural numbering, in the current one."""
        z = np.zeros(K.BLOCK * self.N)
        z[self._canonical_dofs] = u
        return z[self.free_dofs]

    def contact_report(self, u: np.ndarray, theta: float, evaluated: bool = False) -> ContactReport:
        """The contact state of ``(u, theta)`` (see :class:`ContactReport`); ``evaluated``:
        the last evaluation, unguarded and unwatched, was at ``(u, theta)``."""
        if self.contact is None:
            raise ValueError("the problem has no contact (DEROptions.contact is None)")
        if not evaluated:
            guard, watch = self.guard, self.watch
            self.guard = self.watch = False
            try:
                self.evaluate(u, theta)
            finally:
                self.guard, self.watch = guard, watch
        X, Q = self._centreline(u, theta)
        c = self.contact
        pairs = c.candidates(X)
        factor = c.factors(pairs)
        keep = factor > 0.0
        pairs, factor = pairs[keep], factor[keep]
        gaps, stacking, closest = c.gaps(X, Q, pairs, factor)
        return ContactReport(self._contact_active.copy(), self._contact_energy, self._contact_forces.copy(), pairs,
                             gaps, stacking, closest)

    def _to_csc(self, nnz: int):
        """CSC Hessian from the COO triplets; the (constant) pattern is analysed once.

        In the natural numbering (free DOFs increasing) the matrix carries a
        ``band_order`` attribute when the wrap-around couples free unknowns: the unknowns
        with their blocks in the order ``0, N-1, 1, N-2, ...``
        (:func:`ringfold.banded.folded_order`), in which the Hessian is banded despite the
        wrap-around, for the engine's banded LU. Without it the matrix is banded as
        numbered (edge 0 is a loading edge and node 0 is pinned, so the block that closes
        the ring is prescribed), as is a renumbering for contact (:meth:`reorder`).
        ``band_width`` is the band's ``(kl, ku)`` and ``band_symmetric`` says it is a
        Hessian (the banded solver may use Cholesky where it is positive definite).
        """
        n = self.size
        if getattr(self, "_pattern", None) is None or self._pattern[0] != nnz:
            key = self._cols[:nnz] * n + self._rows[:nnz]
            uniq, inverse = np.unique(key, return_inverse=True)
            indices = (uniq % n).astype(np.int32)
            counts = np.bincount(uniq // n, minlength=n)
            indptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int32)
            band_order = None
            if np.all(np.diff(self.free_dofs) > 0):  # natural numbering
                rank = np.empty(self.N, dtype=np.int64)
                rank[folded_order(self.N)] = np.arange(self.N)
                position_key = rank[self.free_dofs // K.BLOCK] * K.BLOCK + self.free_dofs % K.BLOCK
                folded = np.argsort(position_key, kind="stable")
                position = np.empty(n, dtype=np.int64)
                position[folded] = np.arange(n)
                # the natural numbering is banded itself when the wrap-around block is prescribed
                width = bandwidth(indptr, indices, position)
                natural = bandwidth(indptr, indices, np.arange(n))
                band_order, width = (folded, width) if max(width) < max(natural) else (None, natural)
            else:
                width = bandwidth(indptr, indices, np.arange(n))
            self._pattern = (nnz, inverse.astype(np.int64), indices, indptr, len(uniq), band_order, width)
        _, inverse, indices, indptr, m, band_order, width = self._pattern
        return self._csc(K.sum_into_pattern(inverse, self._vals, nnz, m))

    def _csc(self, data: np.ndarray):
        """The CSC Hessian with the values ``data`` of the analysed pattern (see :meth:`_to_csc`)."""
        n = self.size
        _, _, indices, indptr, _, band_order, width = self._pattern
        J = scipy.sparse.csc_matrix((data, indices.copy(), indptr.copy()), shape=(n, n))
        if band_order is not None:
            J.band_order = band_order
        J.band_width = width
        J.band_symmetric = True  # a Hessian (symmetric to round-off: assembled from symmetric blocks)
        return J

    def loading_moments(self, u: np.ndarray, theta: float) -> np.ndarray:
        """``M_bar_L`` of every loading point (half the couple applied there)."""
        self.evaluate(u, theta)
        return self.last_loading_moments(theta)

    def last_loading_moments(self, theta: float) -> np.ndarray:
        """``M_bar_L`` of every rotation load from the last evaluation (at ``theta``):
        half the couple applied there, in the load's sense (for the default loading, the
        loading points' ``M_bar_L``)."""
        reactions = self.last_reactions(theta)
        return np.array([0.5 * r for ld, r in zip(self.loads, reactions) if isinstance(ld, Rotation)])

    def energy_terms(self, u: np.ndarray, theta: float) -> np.ndarray:
        """``[bending, twisting, stretching, gauge, contact]`` normalized energies (the
        contact energy is 0 without contact)."""
        self.evaluate(u, theta)
        return np.append(self._en, self._contact_energy if self.contact is not None else 0.0)

    # --- output ----------------------------------------------------------------------
    def nodes_and_frames(self, u: np.ndarray, theta: float):
        """Node positions (N, 3), node frames (N, 3, 3) and node curvatures (N, 3),
        normalized; node frames average the two adjacent edges' quaternions."""
        Z = self.full_vector(u, theta).reshape(self.N, K.BLOCK)
        X = Z[:, :3]
        Q = Z[:, 3:]
        prev = np.roll(Q, 1, axis=0) * self.wrap[:, None]
        Fn = frames_from_quaternions(prev + Q)
        kap = K.vertex_curvatures(np.ascontiguousarray(Q), self.wrap) / self.lvor[:, None]
        edge_frames = frames_from_quaternions(Q)
        return X, Fn, kap, edge_frames, np.linalg.norm(Q, axis=1)
