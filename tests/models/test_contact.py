"""Self-contact of the full-ring discrete rod (issue 12): the barrier itself, consistency, no penetration.

Meshes are coarse (120 nodes per layer) so that the file runs in a few minutes; the
stability eigenvalues are left out where a test does not look at them.
"""

import math

import numpy as np
import pytest
import scipy.sparse
import scipy.spatial

from ringfold import (
    Loading,
    Material,
    Model,
    PolygonRing,
    Section,
    Stiffness,
    fold,
    summarize,
)
from ringfold.analysis import end_contacts, path_passages
from ringfold.der import ContactOptions, DEROptions
from ringfold.der import contact as C
from ringfold.der.model import DiscreteRingProblem
from ringfold.der.solve import stretch_stiffness_bar
from ringfold.geometry import CoiledPolygonRing, admissible_curvature_range
from ringfold.ring_file import ring_from_dict
from ringfold.testing import check_path_invariants

STIFF = Stiffness(Section(), Material())
T_BAR, H_BAR = Section().thickness / 0.2, Section().height / 0.2  # t / R0, h / R0 of the default specimen

#: The ring file of the issue: two semicircles joined by two straight lines (``ring_file``'s
#: own example, loaded at the start of an arc and half-way round, so not mirror-symmetric).
STADIUM = {"name": "stadium", "R0": 200,
           "pieces": [{"arc": {"radius": 100, "angle": 180}}, {"line": {"length": 150}},
                      {"arc": {"radius": 100, "angle": 180}}, {"line": {"length": 150}}],
           "loading": [{"at": 0.0, "sense": -1}, {"at": 0.5, "sense": -1}]}


def _problem(ring, nodes=60, contact=True, **kw):
    return DiscreteRingProblem(ring, STIFF.alpha, STIFF.beta, stretch_stiffness_bar(ring, Section(), Material(), STIFF),
                               DEROptions(nodes=nodes, contact=contact, **kw))


@pytest.fixture(scope="module")
def contact_folds():
    cache = {}

    def get(ring, nodes_per_layer=120, **contact):
        key = (ring, nodes_per_layer, tuple(sorted(contact.items())))
        if key not in cache:
            options = DEROptions(nodes=nodes_per_layer * ring.layers, stability=False,
                                 contact=ContactOptions(**contact))
            cache[key] = fold(ring, model=Model.DER, options=options)
        return cache[key]

    return get


# --- the contact model itself -----------------------------------------------------------------
def _strands(offset, twist=0.0, slide=0.0, nodes=12, spacing=0.03):
    """Two straight strands along E3 (nodes 0..5 and 6..11, joined by two long closing
    edges that are never candidates): B is ``offset`` (3,) away from A, slid by ``slide``
    along its axis, its frame turned by ``twist`` about its tangent. Frames: e1 = E1,
    e2 = E2 (e3 = E3)."""
    X = np.zeros((nodes, 3))
    half = nodes // 2
    X[:half, 2] = spacing * np.arange(half)
    X[half:, 2] = spacing * np.arange(half)[::-1] + slide
    X[half:] += offset
    # edges of A point along +E3, edges of B along -E3 (B runs back): e1 = E1 for both
    qA = np.array([1.0, 0.0, 0.0, 0.0])
    qB = np.array([0.0, 1.0, 0.0, 0.0])  # half turn about E1: e1 = E1, e2 = -E2, e3 = -E3
    Q = np.tile(qA, (nodes, 1))
    Q[half:] = qB
    if twist:
        c, s = math.cos(0.5 * twist), math.sin(0.5 * twist)
        Q[half:] = [qB[0] * c - qB[3] * s, qB[1] * c + qB[2] * s, qB[2] * c - qB[1] * s, qB[3] * c + qB[0] * s]
    return X, Q


def _model(nodes=12, spacing=0.03, **contact):
    g = ContactOptions(**contact)
    in_plane, out_of_plane = g.distance or (Section().thickness, Section().height)
    geometry = C.ContactGeometry(in_plane / 0.2, out_of_plane / 0.2, g.barrier_width, g.force_scale)
    far = np.c_[np.zeros(nodes), np.zeros(nodes), 10.0 * np.arange(nodes)]  # nothing deployed-close
    return C.SelfContact(geometry, np.full(nodes, spacing), far, np.tile([1.0, 0, 0, 0], (nodes, 1)))


def _contact_state(model, X, Q):
    pairs = np.array([(j, k) for j in range(5) for k in range(6, 11)], dtype=np.int64)
    factor = np.ones(len(pairs))
    energy, active, _, _ = model.values(X, Q, pairs, factor)
    N = len(X)
    grad = np.zeros(7 * N)
    E, rows, cols, vals, nnz, _, forces = model.assemble(X, Q, pairs[active], factor[active], np.arange(7 * N),
                                                           np.zeros(7 * N), grad, np.zeros(7 * N))
    H = scipy.sparse.coo_matrix((vals[:nnz], (rows[:nnz], cols[:nnz])), shape=(7 * N, 7 * N)).toarray()
    return float(energy.sum()), E, grad, H, forces


@pytest.mark.parametrize("direction, twist, distance", [
    ((0.0, 1.0, 0.0), 0.0, T_BAR),                          # side by side in the plane: t
    ((1.0, 0.0, 0.0), 0.0, H_BAR),                          # stacked out of the plane: h
    ((1.0, 0.0, 0.0), 0.5 * math.pi, 0.5 * (T_BAR + H_BAR)),  # one strip across the other: (t + h) / 2
])
def test_two_straight_strands_pressed_together(direction, twist, distance):
    """Two parallel straight strands at centreline distance ``d``: the contact distance
    follows from the section in each direction, every sample of the overlap feels one
    barrier (the windows add up to one), so the total force is
    ``n Phi'(gamma) / D`` with ``gamma = d / D - 1``, and it is internal (statics)."""
    model = _model()
    width, kappa = model.geometry.width, model.prm[C._KAPPA]
    n = np.asarray(direction)
    for x in (0.3, 0.7):  # gap fraction of the barrier width
        d = distance * (1.0 + x * width)
        X, Q = _strands(d * n, twist)
        E, E_assembled, _, _, forces = _contact_state(model, X, Q)
        # samples of the overlap, each against the other strand's lines: the 4 inner nodes
        # and 5 edge midpoints of each strand feel one barrier (their windows add up to
        # one), the 2 end nodes a quarter (half a node, and the window half-way through
        # its transition there): 2 * (4 + 5 + 2 / 4) = 19
        samples = 19.0
        b, db, _ = C.barrier(x, C.BARRIER_LOW)
        assert E == pytest.approx(E_assembled, rel=1e-12)
        # exact for straight strands (the gauge of a separation along a section axis is
        # d / D), up to the round-off of the dot products (1e-12 relative)
        assert E == pytest.approx(samples * kappa * b, rel=1e-9)
        push = float((forces[6:] @ n).sum())  # on strand B, away from A
        assert push == pytest.approx(-samples * kappa * db / (width * distance), rel=1e-9)
        # statics: the contact forces are internal, no net force and no net moment
        assert np.abs(forces.sum(axis=0)).max() < 1e-12 * abs(push)
        assert np.abs(np.cross(X, forces).sum(axis=0)).max() < 1e-10 * abs(push)


@pytest.mark.parametrize("case", ["crossing", "parallel", "blend", "twisted"])
def test_contact_gradient_and_hessian_are_exact(case):
    """Finite differences of the compiled energy, gradient and Hessian, in every regime of
    the weights (edge-edge for crossing edges, point-line for parallel ones, both in the
    mollifier's blend) and with frames turned against each other."""
    rng = np.random.default_rng(11)
    model = _model()
    phi, offset, twist = {"crossing": (1.2, (0.0104, 0, 0), 0.0), "parallel": (0.02, (0, 0.0026, 0), 0.0),
                          "blend": (0.45, (0.0104, 0, 0), 0.0), "twisted": (0.0, (0.0103, 0, 0), 0.7)}[case]
    X, Q = _strands(offset, twist)
    # turn strand B by phi about E1 through its middle, so that it crosses A there, and
    # shake everything a little
    c, s = math.cos(phi), math.sin(phi)
    rot = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    middle = X[6:].mean(axis=0)
    X[6:] = (X[6:] - middle) @ rot.T + middle
    X += 1e-4 * rng.standard_normal(X.shape)
    Q += 1e-3 * rng.standard_normal(Q.shape)
    E0, _, g, H, _ = _contact_state(model, X, Q)
    assert E0 > 0 and np.abs(H - H.T).max() < 1e-10 * np.abs(H).max()
    d = rng.standard_normal(X.size + Q.size)
    N = len(X)

    def shifted(h):
        z = np.concatenate([X, Q], axis=1).ravel() + h * d
        Z = z.reshape(N, 7)
        return _contact_state(model, np.ascontiguousarray(Z[:, :3]), np.ascontiguousarray(Z[:, 3:]))

    h = 1e-7  # central differences: truncation ~ h^2 |E'''|, round-off ~ eps |E'| / h
    (Ep, _, gp, _, _), (Em, _, gm, _, _) = shifted(h), shifted(-h)
    assert (Ep - Em) / (2 * h) == pytest.approx(g @ d, rel=1e-6)
    assert np.abs((gp - gm) / (2 * h) - H @ d).max() < 1e-6 * np.abs(H @ d).max()


def test_problem_derivatives_and_work_conjugacy_with_active_contact(contact_folds):
    """The whole problem at a contact state (the straight hexagon folded to pi, its loading
    corners pressed together, shaken): exact Hessian, ``dR/dtheta`` and ``dU/dtheta = 4 M``
    with the contact energy in ``U``."""
    ring = PolygonRing(6, 0.0)
    result = contact_folds(ring)
    pb = _problem(ring, nodes=120)
    rng = np.random.default_rng(5)
    theta = float(result.path.theta[-1])
    u = result.model_data["unknowns"][-1] + 1e-6 * rng.standard_normal(pb.size)
    ev = pb.evaluate(u, theta)
    assert pb.contact_active > 0 and pb.energy_terms(u, theta)[4] > 0
    d = rng.standard_normal(pb.size)
    h = 1e-7
    dg = (pb.evaluate(u + h * d, theta).residual - pb.evaluate(u - h * d, theta).residual) / (2 * h)
    # the stiff stretching (1e7) and the barrier set the round-off: 1e-6 relative
    assert np.abs(dg - ev.jac_x @ d).max() < 1e-6 * np.abs(ev.jac_x @ d).max()
    dgt = (pb.evaluate(u, theta + h).residual - pb.evaluate(u, theta - h).residual) / (2 * h)
    assert np.abs(dgt - ev.jac_lam).max() < 1e-6 * np.abs(ev.jac_lam).max()

    def U(th):
        return pb.energy_terms(u, th).sum()

    assert (U(theta + h) - U(theta - h)) / (2 * h) == pytest.approx(4 * ev.observables[0], rel=1e-6)


def _contact_triplets(pb, u, theta):
    """The contact Hessian's free-free triplets at ``(u, theta)``, as a sparse matrix."""
    Z = pb.full_vector(u, theta).reshape(pb.N, -1)
    X, Q = np.ascontiguousarray(Z[:, :3]), np.ascontiguousarray(Z[:, 3:])
    c = pb.contact
    pairs = c.candidates(X)
    factor = c.factors(pairs)
    _, active, _, _ = c.values(X, Q, pairs, factor)
    grad, jt = np.zeros(7 * pb.N), np.zeros(pb.size)
    _, rows, cols, vals, nnz, _, _ = c.assemble(X, Q, pairs[active], factor[active], pb.free_index,
                                                np.zeros(7 * pb.N), grad, jt)
    return scipy.sparse.csc_matrix((vals[:nnz], (rows[:nnz], cols[:nnz])), shape=(pb.size, pb.size)), int(active.sum())


def test_the_contact_hessian_joins_the_rings_on_a_cached_pattern(contact_folds):
    """The Hessian with contact is the ring's plus the contact energy's (scipy's sparse sum
    as the reference, to round-off), also when the evaluations alternate between two
    states with different active pairs (the union pattern analysed for one active set is
    reused only for that set)."""
    ring = PolygonRing(6, 0.0)
    result = contact_folds(ring)
    pairs = result.model_data["contact_pairs"]
    first = int(np.flatnonzero(pairs > 0)[0])
    states = [(result.model_data["unknowns"][i], float(result.path.theta[i])) for i in (first, len(pairs) - 1)]
    pb, plain = _problem(ring, nodes=120), _problem(ring, nodes=120, contact=False)
    seen = {}
    for n, (u, theta) in enumerate(states + states):
        J = pb.evaluate(u, theta).jac_x
        contact, active = _contact_triplets(pb, u, theta)
        assert active == pb.contact_active > 0
        reference = (plain.evaluate(u, theta).jac_x + contact).toarray()
        dense = J.toarray()
        assert np.abs(dense - reference).max() <= 1e-12 * np.abs(reference).max()
        if n >= 2:  # the same state again, after the other one: the same matrix, bit for bit
            assert np.array_equal(dense, seen[n - 2])
        seen[n] = dense
    assert pairs[first] != pairs[-1]  # two different active sets


def test_a_corner_is_explained_only_where_a_pair_at_full_distance_enters_the_barrier(contact_folds):
    """``corner_explained`` (the continuation's question at a sharp turn), asked of the path
    points of two folds: on the straight hexagon's, yes across the step where its corners
    come into contact, no back across it (pairs leave) and no on the steps before; on the
    double-layer hexagon's, no across its first step, where its layers (in reach from the
    start, their distance reduced) enter the barrier: that is no onset."""

    def asked(ring, result, i, k, nodes):
        problem = _problem(ring, nodes=nodes, stability=False, contact=ContactOptions())
        x, theta = result.model_data["unknowns"], result.path.theta
        return problem.corner_explained(problem.from_canonical(x[i]), theta[i], problem.from_canonical(x[k]),
                                        theta[k])

    ring = PolygonRing(6, 0.0)
    result = contact_folds(ring)
    pairs = result.model_data["contact_pairs"]
    onset = int(np.argmax(pairs > 0))
    assert onset > 2 and pairs[onset - 1] == 0
    assert asked(ring, result, onset - 1, onset, 120)
    assert not asked(ring, result, onset, onset - 1, 120)
    assert not any(asked(ring, result, i, i + 1, 120) for i in (onset - 3, onset - 2))

    coiled = CoiledPolygonRing(6, 2, 0.0)
    result = contact_folds(coiled)
    pairs = result.model_data["contact_pairs"]
    assert pairs[1] > pairs[0]  # layer pairs entered the barrier on the first step
    assert not asked(coiled, result, 0, 1, 240)


def test_the_union_pattern_is_the_sorted_union_and_maps_both_sets_into_it():
    """``_kernels.union_pattern`` against numpy's set union of the keys ``col * n + row``: the
    same CSC arrays, every entry of the pattern and every extra entry (some shared) found
    at its key's place."""
    from ringfold.der import _kernels as K

    rng = np.random.default_rng(9)
    n = 200
    A = scipy.sparse.random(n, n, density=0.05, random_state=1, format="csc")
    A.sort_indices()
    indptr, indices = A.indptr.astype(np.int32), A.indices.astype(np.int32)
    elastic = np.repeat(np.arange(n), np.diff(indptr)) * n + indices
    extra = np.unique(np.concatenate([rng.integers(0, n * n, 300), rng.choice(elastic, 50)]))
    u_indptr, u_indices, elastic_map, extra_map = K.union_pattern(indptr, indices, extra // n, extra % n)
    union = np.union1d(elastic, extra)
    assert u_indices.dtype == np.int32 and u_indptr.dtype == np.int32
    assert np.array_equal(u_indices, union % n)
    assert np.array_equal(u_indptr, np.concatenate([[0], np.cumsum(np.bincount(union // n, minlength=n))]))
    assert np.array_equal(union[elastic_map], elastic) and np.array_equal(union[extra_map], extra)


def test_the_sweep_finds_every_pair_and_only_those():
    """``box_pairs`` (sweep and prune) against brute force over all pairs: the same sorted
    pairs for random boxes of mixed sizes, and, with a reach, the midpoint pairs within it
    that scipy's KD-tree finds, with the ring filters (more than two edges and the
    exclusion arc apart) applied to both."""
    rng = np.random.default_rng(7)
    N = 300
    ell = rng.uniform(0.5, 1.5, N) * 2 * math.pi / N
    s_end = np.cumsum(ell)
    s_mid, length = s_end - 0.5 * ell, float(s_end[-1])
    min_arc = 0.05
    j, k = np.triu_indices(N, 1)
    ds = np.abs(s_mid[k] - s_mid[j])
    ring_ok = (np.minimum(k - j, N - (k - j)) > 2) & (np.minimum(ds, length - ds) - 0.5 * (ell[j] + ell[k]) >= min_arc)
    centre = rng.uniform(-1.0, 1.0, (N, 3))
    half = rng.uniform(0.0, 0.02, (N, 3)) * np.where(rng.random((N, 1)) < 0.05, 20.0, 1.0)  # a few long boxes
    lo, hi = centre - half, centre + half
    overlap = np.all((lo[k] <= hi[j]) & (lo[j] <= hi[k]), axis=1)
    expected = np.stack([j, k], axis=1)[overlap & ring_ok]
    got = C.box_pairs(lo, hi, s_mid, ell, length, min_arc, centre, 0.0)
    assert len(expected) > 50 and np.array_equal(got, expected)
    reach = 0.15
    tree = scipy.spatial.cKDTree(centre).query_pairs(reach, output_type="ndarray")
    tree = np.sort(tree, axis=1)
    within = np.zeros((N, N), dtype=bool)
    within[tree[:, 0], tree[:, 1]] = True
    expected = np.stack([j, k], axis=1)[within[j, k] & ring_ok]
    got = C.box_pairs(centre - 0.5 * reach, centre + 0.5 * reach, s_mid, ell, length, min_arc, centre, reach)
    assert len(expected) > 50 and np.array_equal(got, expected)


def test_swept_boxes_hold_every_pair_the_motion_brings_close():
    """``SelfContact._swept_pairs``: every pair whose edges come within ``2 pad`` at some
    point of a straight-line motion (sampled finely, distances by the segments' closest
    points) is among the pairs whose padded swept boxes overlap."""
    pb = _problem(PolygonRing(6, 0.0), nodes=120)
    c = pb.contact
    Z = pb.full_vector(pb.deployed_guess(), 0.0).reshape(pb.N, -1)
    X0 = np.ascontiguousarray(Z[:, :3])
    rng = np.random.default_rng(11)
    X1 = X0 + 0.1 * rng.standard_normal(X0.shape)
    pad = 0.03
    swept = {tuple(p) for p in c._swept_pairs(X0, X1, pad)}
    close = set()
    for jj, kk in c._swept_pairs(X0, X1, 1.0):  # a superset to sample from: pads of 1 R0
        for tau in np.linspace(0.0, 1.0, 41):
            X = X0 + tau * (X1 - X0)
            d2 = C.segment_closest_points(X[jj], X[(jj + 1) % pb.N], X[kk], X[(kk + 1) % pb.N])[2]
            if d2 <= (2 * pad) ** 2:
                close.add((int(jj), int(kk)))
                break
    assert len(close) > 20 and close <= swept


def test_verlet_lists_give_what_a_fresh_search_gives():
    """Candidate pairs from a Verlet list (kept while no midpoint moved by more than half
    the margin, rebuilt past it) equal a fresh search's, for small and large moves."""
    ring = PolygonRing(6, 0.0)
    pb = _problem(ring, nodes=120)
    c = pb.contact
    Z = pb.full_vector(pb.deployed_guess(), 0.0).reshape(pb.N, -1)
    X = np.ascontiguousarray(Z[:, :3])
    rng = np.random.default_rng(3)
    radius = 0.3  # many pairs of the deployed hexagon (R0 = 1)
    c._pairs_within(X, radius, c.exclusion, "test")
    for scale in (1e-3, 1e-2, 0.2, 1e-3):
        Y = X + scale * rng.standard_normal(X.shape)
        listed = c._pairs_within(Y, radius, c.exclusion, "test")
        fresh = c._pairs_within(Y, radius, c.exclusion)
        assert len(fresh) > 10 and np.array_equal(listed, fresh)
    c._verlet.clear()
    c._pairs_within(X, radius, c.exclusion, "test")  # a list built for X
    mid_ref, reach, _, listed = c._verlet["test"]
    half_margin = 0.5 * (reach - radius)
    for move, usable in ((0.95 * half_margin, True), (1.05 * half_margin, False)):
        near, complete = C.verlet_pairs(X + [move, 0.0, 0.0], mid_ref, reach, radius, listed)
        assert complete is usable
        if usable:  # a rigid shift keeps every distance: the list's pairs within the radius
            assert np.array_equal(near, c._pairs_within(X, radius, c.exclusion))


def test_a_straight_motion_through_a_strand_is_caught():
    """The guard against tunnelling: moving strand B straight through strand A in one
    update (both end configurations apart) is a crossing; moving it alongside is not."""
    model = _model()
    X0, _ = _strands((0.0, 2 * T_BAR, 0.0))
    X1, _ = _strands((0.0, -2 * T_BAR, 0.0))
    X2, _ = _strands((0.0, 3 * T_BAR, 0.0), slide=0.01)
    assert model.crosses(X0, X1)
    assert not model.crosses(X0, X2)


@pytest.mark.parametrize("start, end, expected", [
    (3.0, 0.5, 0.6),   # outside the barrier (gap 2): stops at its edge, 1.5 t: (3 - 1.5) / 2.5
    (1.2, 0.7, 0.2),   # inside it (gap 0.2): stops at half the gap, 1.1 t: (1.2 - 1.1) / 0.5
    (1.2, 2.0, 1.0),   # moving apart: the whole update
])
def test_an_update_towards_a_strand_stops_where_the_barrier_allows(start, end, expected):
    """Conservative advancement of an update that moves strand B straight at strand A,
    side by side (contact distance t): the fraction of the update at which the centreline
    distance first reaches ``t (1 + min(width, gap / 2))`` (width 0.5), found to within
    1 % of the way from the start to that target and never beyond it."""
    model = _model()
    X0, Q0 = _strands((0.0, start * T_BAR, 0.0))
    X1, _ = _strands((0.0, end * T_BAR, 0.0))
    pairs = np.array([(j, k) for j in range(5) for k in range(6, 11)], dtype=np.int64)
    tau = C.closing_fraction(X0, Q0, X1, pairs, np.ones(len(pairs)), model.prm)
    if expected == 1.0:
        assert tau == 1.0
        return
    gap = start - 1.0
    target = 1.0 + min(model.geometry.width, C.CLOSING * gap)
    assert target == pytest.approx((start - expected * (start - end)), rel=1e-12)  # the case's arithmetic
    slack = 0.01 * (start - target) / abs(start - end)
    assert expected - slack <= tau <= expected
    # the stopped configuration is at least as far apart as the target
    Xs = X0 + tau * (X1 - X0)
    gaps, _, _ = C.pair_gaps(Xs, Q0, pairs, np.ones(len(pairs)), model.prm)
    assert gaps.min() >= target - 1.0 - 1e-12


def test_an_update_sliding_along_a_strand_is_admitted_whole():
    """A strand that slides along its neighbour at a constant distance (inside the barrier)
    closes no gap: the whole update is admitted, however long."""
    model = _model()
    X0, Q0 = _strands((0.0, 1.2 * T_BAR, 0.0))
    X1, _ = _strands((0.0, 1.2 * T_BAR, 0.0), slide=0.02)
    pairs = np.array([(j, k) for j in range(5) for k in range(6, 11)], dtype=np.int64)
    assert C.closing_fraction(X0, Q0, X1, pairs, np.ones(len(pairs)), model.prm) == 1.0


def _factors_by_lookup(model, pairs):
    """The factors' rule as stated: the smallest factor of the close pairs' keys in the
    3 x 3 cells round the pair's cells ``(cj, ck)`` or round ``(ck, cj)``, cut below
    DEPLOYED_FACTOR_MIN (18 lookups per pair)."""
    n, keys, kf = model._cells, model._keys, model._key_factor
    cj, ck = model._cell_of(pairs[:, 0]), model._cell_of(pairs[:, 1])
    f = np.ones(len(pairs))
    for a in (-1, 0, 1):
        for b in (-1, 0, 1):
            for key in (((cj + a) % n) * n + (ck + b) % n, ((ck + b) % n) * n + (cj + a) % n):
                idx = np.minimum(np.searchsorted(keys, key), len(keys) - 1)
                hit = keys[idx] == key
                f[hit] = np.minimum(f[hit], kf[idx[hit]])
    f[f < C.DEPLOYED_FACTOR_MIN] = 0.0
    return f


@pytest.mark.parametrize("sides, c", [(6, -2.09), (4, 1.0)])
def test_the_spread_factors_follow_the_close_pairs_rule(sides, c):
    """Double-layer rings, whose layers lie within the barrier's reach when deployed: the
    pairs' factors from the spread keys (one lookup per pair) equal the rule's 18 lookups
    per pair, for random pairs and for the deployed close pairs (bit for bit)."""
    from ringfold.section import Material, Section, Stiffness

    ring = CoiledPolygonRing(sides, 2, c)
    st = Stiffness(Section(), Material())
    model = DiscreteRingProblem(ring, st.alpha, st.beta, 1e5, DEROptions(nodes=240, contact=True), Section()).contact
    assert len(model._keys) > 100
    rng = np.random.default_rng(7)
    close, _ = model.deployed_pairs
    pairs = np.vstack([np.sort(rng.integers(0, model.N, size=(5000, 2)), axis=1), close])
    f = model.factors(pairs)
    assert np.array_equal(f, _factors_by_lookup(model, pairs))
    assert np.any((f > 0.0) & (f < 1.0)) and np.any(f == 0.0) and np.any(f == 1.0)  # every kind occurs


# --- consistency with the contact-free model ----------------------------------------------------
def test_contact_never_active_changes_nothing():
    """The straight hexagon folded to theta = 2.2, before any strands come within reach:
    with contact on, every number equals the contact-free fold's (bit for bit: contact
    adds exact zeros and keeps the natural numbering)."""
    loading = Loading(theta_end=2.2)
    plain = fold(PolygonRing(6, 0.0), model=Model.DER, options=DEROptions(nodes=120), loading=loading)
    touch = fold(PolygonRing(6, 0.0), model=Model.DER, options=DEROptions(nodes=120, contact=True), loading=loading)
    assert touch.model_data["contact_pairs"].max() == 0
    assert np.min(touch.model_data["contact_min_gap"]) > 5  # the closest strands are > 5 contact distances apart
    assert len(touch.path) == len(plain.path)
    for name in ("theta", "moment_bar", "energy_bar", "arclength", "residual_norm"):
        assert np.array_equal(getattr(touch.path, name), getattr(plain.path, name)), name
    assert np.array_equal(touch.points, plain.points)
    # the eigenvalues come from ARPACK with a random start vector: two contact-free runs
    # differ by ~1e-11 already (measured 1e-11 of 0.02)
    np.testing.assert_allclose(touch.path.lowest_eigenvalue, plain.path.lowest_eigenvalue, rtol=1e-8)
    check_path_invariants(touch)


def test_work_conjugacy_along_a_path_with_active_contact(contact_folds):
    """The straight hexagon's fold presses its loading corners together from theta ~ 2.43:
    ``dU/ds = 4 M dtheta/ds`` along the whole path with the contact energy in ``U``."""
    result = contact_folds(PolygonRing(6, 0.0))
    md = result.model_data
    assert result.status.ok and md["contact_pairs"][-1] > 0
    assert md["contact_energy_bar"][-1] > 0
    check_path_invariants(result)  # includes work conjugacy to 1e-5 of max |dU/ds|
    p = result.path
    active = md["contact_pairs"] > 0
    scale = np.abs(p.denergy_ds).max()
    assert np.abs(p.denergy_ds - 4 * p.moment_bar * p.dtheta_ds)[active].max() < 1e-5 * scale
    # the contact forces are internal: they add up to nothing at every point
    forces = md["contact_forces_bar"]
    assert np.abs(forces.sum(axis=1)).max() < 1e-9 * np.abs(forces).max()


def test_end_state_reports_where_strands_touch(contact_folds):
    """The model_data keys of a contact fold: per point and per node, and the touching
    pairs of the end state (the straight hexagon's loading corners pressed together side by
    side, and its mid-sides s = L/4, 3L/4 on each other)."""
    result = contact_folds(PolygonRing(6, 0.0))
    md = result.model_data
    p, N = len(result.path), len(result.node_s)
    assert md["contact_pairs"].shape == (p,) and md["contact_min_gap"].shape == (p,)
    assert md["contact_forces_bar"].shape == (p, N, 3) and md["contact_energy_bar"].shape == (p,)
    pairs = md["contact_end_pairs"]
    assert len(pairs) > 0 and md["contact_end_gaps"].shape == (len(pairs),)
    assert np.all(md["contact_end_gaps"] < md["contact_barrier_width"])
    assert md["contact_end_separation_bar"].shape == (len(pairs), 3)
    # the loading points are at s = 0 and L / 2: their corners (rc = 0.025 R0, a few edges)
    # are pressed together, pair by pair (arc lengths within 2 % of the ring of them)
    L = result.ring.length
    s = md["contact_end_s"] / L
    near = np.abs(((2 * s + 0.5) % 1.0) - 0.5) / 2  # distance to 0 or 1/2, in units of L
    assert np.any(np.all(near < 0.02, axis=1))
    # corner A lies beside corner B in the ring's plane (their separation along the
    # thickness: out-of-plane share 0), the mid-sides between them partly stacked
    at_corners = np.all(near < 0.02, axis=1)
    assert np.all(md["contact_end_stacking"][at_corners] < 0.05)
    # the forces act where the strands touch: every node with a contact force belongs to
    # a touching pair
    loaded = np.flatnonzero(np.linalg.norm(md["contact_forces_bar"][-1], axis=1) > 1e-9)
    assert set(loaded) <= set(pairs.ravel()) | set((pairs + 1).ravel() % N)
    np.testing.assert_allclose(md["contact_distance_bar"], [T_BAR, H_BAR])
    # the same pairs as analysis.end_contacts reads them: positions over L, side by side at
    # the corners (no strand on top)
    touching = end_contacts(result)
    assert len(touching) == len(pairs)
    np.testing.assert_allclose([c.s for c in touching], s % 1.0, atol=1e-12)
    assert all(not c.stacked and c.on_top is None for c, corner in zip(touching, at_corners) if corner)
    assert [c.gap for c in touching] == list(md["contact_end_gaps"])
    # the shapes figure marks them, and says the end is not flat (no loops to count)
    import matplotlib.pyplot as plt

    from ringfold.plotting import plot_shapes

    fig = plot_shapes(result)
    ax = fig.axes[0]
    marks = [line for line in ax.lines if line.get_gid() == "touching"]
    assert len(marks) == 1 and len(marks[0].get_xdata()) == len(touching)
    assert summarize(result).null_reasons.get("loops") and ax.get_title().startswith("not flat")
    plt.close(fig)


def test_bad_contact_options():
    with pytest.raises(ValueError, match="distance"):
        ContactOptions(distance=(1e-3, -1.0))
    with pytest.raises(ValueError, match="barrier_width"):
        ContactOptions(barrier_width=0.0)
    with pytest.raises(ValueError, match="force_scale"):
        ContactOptions(force_scale=-1.0)
    with pytest.raises(ValueError, match="contact"):
        DEROptions(contact="on")
    assert DEROptions(contact=True).contact == ContactOptions()
    assert DEROptions(contact=False).contact is None
    assert ContactOptions(distance=1e-3).distance == (1e-3, 1e-3)
    # the refined mesh keeps the contact
    refined = DEROptions(nodes=100, contact=True).refined(2.0, PolygonRing(6, 0.0))
    assert refined.nodes == 200 and refined.contact == ContactOptions()


def test_convergence_as_the_barrier_tightens():
    """The straight hexagon with its loading corners pressed together: halving the barrier
    width halves the error of U and M at theta = pi (observed order 1; measured 1.00 to
    1.10 over widths 1 to 1/16 at this mesh), and the end gap follows the width."""
    widths = (0.5, 0.25, 0.125)
    ends = []
    for w in widths:
        r = fold(PolygonRing(6, 0.0), model=Model.DER,
                 options=DEROptions(nodes=120, stability=False, contact=ContactOptions(barrier_width=w)))
        assert r.status.ok
        ends.append((r.path.energy_bar[-1], r.path.moment_bar[-1], r.model_data["contact_min_gap"][-1] / w))
    ends = np.array(ends)
    for column in (0, 1):
        d = np.abs(np.diff(ends[:, column]))
        order = math.log2(d[0] / d[1])
        print(f"\nbarrier widths {widths}: {'UM'[column]} differences {d}, observed order {order:.2f}")
        assert 0.8 < order < 1.3  # first order: the pressed gap is a fixed fraction of the width
    # the pressed corners sit at the same fraction of the barrier width (~0.4) whatever it is
    assert np.ptp(ends[:, 2]) < 0.05


# --- no penetration along the paths ----------------------------------------------------------------
def _min_gap(result):
    return float(np.min(result.model_data["contact_min_gap"]))


def test_stadium_does_not_pass_through_itself(contact_folds):
    """The issue's stadium passes through itself without contact (and is called foldable,
    19.9 % packing). With contact its strands meet at theta ~ 2.51 and the path cannot go
    on through them: it folds back (measured: up to theta = 2.59, then back to the flat
    ring) while every gap stays open (measured min gap +0.42 of the contact distance)."""
    ring = ring_from_dict(STADIUM)
    result = contact_folds(ring)
    check_path_invariants(result)
    md = result.model_data
    first = result.path.theta[np.flatnonzero(md["contact_pairs"])[0]]
    assert 2.4 < first < 2.6
    # the barrier keeps every converged state out of contact: gap >= 0 (0 = touching)
    assert _min_gap(result) >= 0.0
    assert result.path.theta.max() < math.pi - 0.3  # it never reaches the folded state


def test_concave_limit_hexagon_does_not_pass_through_itself(contact_folds):
    """The single-layer hexagon at its concave limit: its hairpin corners' legs meet at
    theta ~ 1.97; with contact it still turns inside out (one loop) without any strand
    passing another (measured min gap +0.21)."""
    ring = PolygonRing(6, admissible_curvature_range(6)[0])
    result = contact_folds(ring)
    check_path_invariants(result)
    assert result.status.ok
    assert result.model_data["contact_pairs"].max() > 0
    assert _min_gap(result) >= 0.0
    s = summarize(result)
    assert s.loops == 1


@pytest.mark.parametrize("ring", [ring_from_dict(STADIUM), PolygonRing(6, admissible_curvature_range(6)[0])],
                         ids=["stadium", "hexagon-concave-limit"])
def test_strands_that_pass_through_each_other_without_contact_go_round_with_it(contact_folds, ring):
    """An independent check of no tunnelling: the signed volume of every pair of strands
    between consecutive path points (analysis.path_passages, which knows nothing of the
    barrier) changes sign on the contact-free path and never on the path with contact."""
    free = fold(ring, model=Model.DER, options=DEROptions(nodes=120, stability=False))
    assert len(path_passages(free)) >= 1
    assert path_passages(contact_folds(ring)) == ()


@pytest.mark.slow
@pytest.mark.parametrize("sides, c", [(4, -1.0), (6, 0.0)])
def test_double_layer_rings_do_not_pass_through_themselves(contact_folds, sides, c):
    """The double-layer square (c = -1) and hexagon (c = 0): the deployed layers are in the
    barrier's reach from the start (their offset is below h almost everywhere, so their
    contact distance is reduced to keep the deployed ring stress-free, and left out where
    they pass through each other); along the path no other pair closes beyond it
    (measured at 120 nodes per layer: the square's path climbs through branch points to a
    fold at theta = 1.566, turns back and stops at theta = 1.33, where the loading presses
    two strands into contact: min gap +7e-14, touching; the hexagon's reaches pi with min
    gap +0.03)."""
    ring = CoiledPolygonRing(sides, 2, c)
    result = contact_folds(ring)
    check_path_invariants(result, residual_tol=1e-3, frame_tol=1e-3)
    md = result.model_data
    assert md["contact_pairs"][1:].min() > 0  # the layers touch all along
    assert md["contact_reduced_pairs"] > 0 and md["contact_left_out_pairs"] > 0
    assert _min_gap(result) >= 0.0
    assert result.path.theta.max() > 1.0


def _double_layer_study_cases():
    from ringfold.studies.catalog import builtin_study

    cases = []
    for name in ("double-square", "double-hexagon"):
        for case in builtin_study(name).cases:
            cases.append(pytest.param(case.ring, id=f"{name}-c{case.ring.curvature:+.4f}"))
    return cases


@pytest.mark.slow
@pytest.mark.parametrize("ring", _double_layer_study_cases())
def test_every_double_layer_study_case_keeps_its_strands_apart(ring):
    """No penetration along every path of the double-layer studies with contact on (the
    study's cases, its curvatures clamped to the admissible range as the study does; 120
    nodes per layer, the first 800 steps): the smallest gap stays at or above the contact
    distance (gap >= 0 in units of it; measured at 120 nodes per layer: +0.02 to +0.28),
    and, independently of the barrier, the signed-volume search finds no passage of one
    strand through another between consecutive path points."""
    import dataclasses

    from ringfold.der.solve import DEFAULT_CONTINUATION

    result = fold(ring, model=Model.DER, options=DEROptions(nodes=240, stability=False, contact=ContactOptions()),
                  continuation=dataclasses.replace(DEFAULT_CONTINUATION, max_steps=800))
    assert len(result.path) > 10  # a path to check, not a failed start
    assert _min_gap(result) >= 0.0
    assert path_passages(result) == ()


@pytest.mark.slow
def test_double_layer_square_near_its_convex_limit_does_not_fold():
    """The double-layer square at c = 2.41 (convex limit 2.4142). Without contact its path
    runs through itself to pi (self-intersecting end). With contact the branch from the
    flat ring never reaches the folded state: it climbs to theta ~ 3.03 through a series
    of folds and turns back, with every gap open (measured: theta_max = 3.034 after 1332
    steps, min gap +0.004 over the whole 4558-point path). The test follows it until it
    has turned back."""
    import dataclasses

    from ringfold.der.solve import DEFAULT_CONTINUATION

    ring = CoiledPolygonRing(4, 2, 2.41)
    settings = dataclasses.replace(DEFAULT_CONTINUATION, max_steps=1400)
    result = fold(ring, model=Model.DER, options=DEROptions(nodes=240, stability=False, contact=True),
                  continuation=settings)
    check_path_invariants(result, residual_tol=1e-3, frame_tol=1e-3)
    p = result.path
    top = int(np.argmax(p.theta))
    assert 2.9 < p.theta[top] < math.pi - 0.05      # never folded
    assert p.theta[-1] < p.theta[top] - 0.01       # and on its way back
    assert any(sp.kind.value == "turning_point" and sp.index >= top - 1 for sp in result.special_points)
    assert _min_gap(result) >= 0.0
    assert result.model_data["contact_pairs"][top] > 0
