"""Fold a ring with the full-ring discrete rod (SPEC 5): path, stability, configurations.

Contract: follow :class:`~ringfold.der.model.DiscreteRingProblem` from the flat ring to
``theta_end`` with the shared continuation engine (sparse Jacobians), compute the lowest
eigenvalues of the constrained Hessian at every accepted point, and return the same
:class:`~ringfold.results.FoldResult` as every model.

``model_data`` holds, per path point ``p`` (besides the unknowns and eigenvalues):
``loading_moments`` (p, r) the half couples ``M_bar_L`` of the ``r`` rotation loads (the
loading points' for the default loading); ``load_prescribed`` (p, n) and
``load_reactions_bar`` (p, n) every load's prescribed value and work-conjugate reaction
(:class:`ringfold.loads.LoadCurves` reads them: rad and ``M R0 / GJ`` for a rotation,
``R0`` and ``F R0^2 / GJ`` for a displacement); ``gauge_reactions_bar`` (p,) the largest
reaction at the pins that hold the rigid motions (zero up to the Newton residual).

With self-contact (``DEROptions.contact``) the path is followed in pieces: whenever the
problem asks for its edges to be renumbered (a contact joins edges far apart in the
numbering, see :mod:`ringfold.der.model`), the piece stops, the edges are renumbered at
the last point that moves forward in ``theta`` and the path restarts there; the pieces
are joined into one branch (in the natural numbering). Every step is guarded against
strands passing through each other. ``model_data`` then also holds, per path point
``p`` and output node ``n`` (ordered like ``result.node_s``; edge ``i`` runs from output
node ``i`` to ``i + 1``):

- ``contact_pairs`` (p,) int: edge pairs with a nonzero contact energy;
- ``contact_min_gap`` (p,) float: smallest true gap over contact distance,
  ``min |Delta| / (f D) - 1`` over the candidate pairs (0: touching; ``inf``: no pair
  within reach);
- ``contact_energy_bar`` (p,): the contact energy, in ``GJ / R0`` (part of ``U_bar``);
- ``contact_forces_bar`` (p, N, 3): contact force on every node, in ``GJ / R0^2``;
- ``contact_end_pairs`` (m, 2) int, ``contact_end_gaps`` (m,), ``contact_end_stacking``
  (m,), ``contact_end_separation_bar`` (m, 3), ``contact_end_s`` (m, 2): the pairs of the
  last point whose gap is within the barrier width (touching): their edges, relative gaps,
  out-of-plane share of the separation (1 stacked, 0 side by side), separation vector from
  the first edge's closest point to the second's (in ``R0``; its sign along the folded
  plane's normal says which strand lies on top), and the arc lengths (m, from the first
  loading point) of the two closest points;
- ``contact_distance_bar`` (2,): in-plane and out-of-plane contact distances over ``R0``;
  ``contact_barrier_width``, ``contact_force_scale``; ``contact_renumberings`` (int);
  ``contact_reduced_pairs`` / ``contact_left_out_pairs`` (int): deployed pairs whose
  contact distance was reduced to keep the deployed ring stress-free / left out (coiled
  rings whose deployed layers pass through each other).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable

import numpy as np
import scipy.sparse
import scipy.sparse.linalg

from .. import banded
from ..banded import BandedLU
from ..continuation import (
    Branch,
    ContinuationSettings,
    SpecialPoint,
    SpecialPointKind,
    Status,
    continue_branch,
    load_kernels,
)
from ..geometry import CircleRing, Ring
from ..interpolation import hermite, hermite_stationary_points
from ..results import FoldResult, Loading, Model, result_from_branch
from ..section import Material, Section, Stiffness
from ..workers import start_helper
from ._kernels import sum_into_union, union_pattern
from .model import CROSSING_CHECK_RESIDUAL, DiscreteRingProblem
from .options import DEROptions

__all__ = ["DEFAULT_CONTINUATION", "lowest_eigenvalues", "solve"]

#: Newton tolerances of the discrete ring: its Hessian spans the stiff stretching
#: (``EA R0^2 / GJ ~ 1e6`` over edges of ~0.03 R0) to the soft bending, so the residual's
#: round-off floor is ~1e-8; Newton also stops once its update is below 1e-10. Its
#: correctors need 3-5 iterations from any predictor, however short the step (the
#: predictor's stretching residual), so steps cut short regrow in proportion to the
#: iterations saved (``step_regrowth = 1``): after a contact's onset cut them to 1e-4,
#: in about 14 steps instead of 28. (Everywhere, that exponent made the double-layer
#: square's path at c = 1 erratic: it stopped at theta = 2.01.) Past such a corner the
#: tangent's turning sets how fast they regrow, up to 8x per step (``regrowth_limit``):
#: the contact fold of the straight hexagon takes 140 points instead of 167.
DEFAULT_CONTINUATION = ContinuationSettings(tolerance=1e-7, step_tolerance=1e-10, target_iterations=5,
                                            max_iterations=12, max_tangent_angle=0.3, max_step=5.0,
                                            step_regrowth=1.0, regrowth_limit=8.0)


#: Restarts of a contact path for renumbering its edges before it is given up, and
#: pieces (renumberings, turning points, careful stretches) in all.
MAX_RENUMBERINGS = 40
MAX_PIECES = 200

#: Largest residual ``max |R|`` of an accepted point of a contact path (the full ring's
#: invariant tolerance, :data:`ringfold.testing.DEFAULT_TOLERANCES`); beyond it the path
#: restarts from the last good point with :data:`CAREFUL_STEPS` steps scaled by
#: ``CAREFUL_FACTOR`` (per failed attempt, at most :data:`MAX_CAREFUL` times in a row).
#: The problem checks for strands passing through each other wherever the residual is
#: this small, so every kept point is checked.
RESIDUAL_LIMIT = CROSSING_CHECK_RESIDUAL
CAREFUL_STEPS = 20
CAREFUL_FACTOR = 0.2
MAX_CAREFUL = 4
#: A piece whose steps became too small restarts (carefully) this many points back, at
#: a point converged to ``max |R| <= RESTART_RESIDUAL``.
STEP_BACK = 3
RESTART_RESIDUAL = 1e-6

#: A contact path restarts at its last point that moves towards increasing ``theta`` (the
#: restart orients its tangent that way) with at least this fraction of the piece's
#: largest ``dtheta/ds`` (away from a fold, where that orientation is ill-defined).
RESTART_TANGENT = 0.05


#: Lanczos basis size of :func:`lowest_eigenvalues` (ARPACK's ``ncv``; ``None``: its
#: default, 20). 12 vectors find the three lowest eigenvalues of the folding hexagon with
#: 14 instead of 21 shift-invert solves per point, the same values to ~1e-12 (relative).
LANCZOS_VECTORS: int | None = 12


#: Shifts tried by :func:`lowest_eigenvalues`: the first, then ten times lower each time,
#: this many in all, until the shifted Hessian is positive definite.
SHIFT_TRIES = 8


def _definite_solver(J, shift: float, permc_spec: str, last: bool):
    """``(solve, definite)`` for ``J - shift I``: a factorisation's solve and whether it
    proved the matrix positive definite (Cholesky, or an LDL^T with positive pivots). On
    the sparse path an indefinite matrix gets a pivoted LU only on the ``last`` try
    (``solve`` is None before)."""
    n = J.shape[0]
    banded = (BandedLU.factor(J.tocsc(), getattr(J, "band_order", None), shift,
                              width=getattr(J, "band_width", None), symmetric=True)
              if permc_spec == "NATURAL" else None)
    if banded is not None:  # the Hessian is banded in its ``band_order``: LAPACK's banded Cholesky or LU
        return banded.solve, banded.cholesky
    shifted = (J - shift * scipy.sparse.identity(n, format="csc")).tocsc()
    # without pivoting (symmetric mode) the LU of a symmetric matrix is its LDL^T: positive
    # pivots only exactly when it is positive definite (Sylvester)
    try:
        lu = scipy.sparse.linalg.splu(shifted, permc_spec=permc_spec, diag_pivot_thresh=0.0,
                                      options={"SymmetricMode": True})
        if np.all(lu.U.diagonal() > 0.0):
            return lu.solve, True
    except RuntimeError:  # a zero pivot: not positive definite
        pass
    if not last:
        return None, False
    return scipy.sparse.linalg.splu(shifted, permc_spec=permc_spec, diag_pivot_thresh=0.1).solve, False


def lowest_eigenvalues(J, k: int = 3, shift: float = -1e-3, permc_spec: str = "NATURAL") -> np.ndarray:
    """The ``k`` lowest eigenvalues of the symmetric sparse ``J`` (sorted).

    Shift-invert Lanczos about a shift below the whole spectrum, where the ``k``
    eigenvalues nearest the shift are the ``k`` lowest: ``shift`` first (just below zero:
    the soft, physical modes of the ring, eigenvalues ~1e-2 in normalized units at the
    default mesh), then ten times lower until ``J - shift I`` is positive definite (at
    most :data:`SHIFT_TRIES` shifts; past them, the ``k`` nearest the last). A stable
    configuration passes at the first shift; an unstable one, whose negative eigenvalue a
    shift above it could miss, costs a few factorisations more. A negative eigenvalue
    marks an unstable direction under angle control. The shifted matrix is factored by
    LAPACK's banded Cholesky (banded LU where it is not positive definite;
    :class:`ringfold.banded.BandedLU`) when it is banded in its ``band_order`` (as the
    problem's Hessians are without contact), else by SuperLU with the column ordering
    ``permc_spec`` (the natural one suits a Hessian numbered along the ring, or renumbered
    for its contacts by :meth:`DiscreteRingProblem.reorder`). The Lanczos start vector is
    fixed (not ARPACK's random one), so identical inputs give identical values.
    """
    n = J.shape[0]
    try:
        for attempt in range(SHIFT_TRIES):
            solve, definite = _definite_solver(J, shift, permc_spec, last=attempt == SHIFT_TRIES - 1)
            if definite or attempt == SHIFT_TRIES - 1:
                break
            shift *= 10.0
        op = scipy.sparse.linalg.LinearOperator((n, n), matvec=solve, dtype=float)
        k_found = min(k, n - 2)
        ncv = None if LANCZOS_VECTORS is None else min(n, max(2 * k_found + 1, LANCZOS_VECTORS))
        vals = scipy.sparse.linalg.eigsh(J, k=k_found, sigma=shift, OPinv=op, which="LM", tol=1e-6,
                                         v0=np.cos(0.7 * np.arange(n)) + 0.5, return_eigenvectors=False,
                                         maxiter=5000, ncv=ncv)
    except (scipy.sparse.linalg.ArpackNoConvergence, RuntimeError):
        return np.full(k, np.nan)
    return np.sort(vals)


def stretch_stiffness_bar(ring: Ring, section: Section, material: Material, stiffness: Stiffness) -> float:
    """``EA R0^2 / GJ`` of the strip (``A = t h``)."""
    EA = material.youngs_modulus * section.thickness * section.height
    return EA * ring.R0**2 / stiffness.GJ


#: Steps of the rest-curvature homotopy that finds a prestressed or 3D ring's deployed state
#: (first try; halved where Newton fails, down to 1/1024 of the way).
DEPLOY_STEPS = 8


def _load_contact_kernels(problem: DiscreteRingProblem, guess: np.ndarray, share: str = "all") -> None:
    """Run the contact kernels once on a copy of the deployed ring with one edge moved onto
    another (half the contact distance away), so that their loading or compiling happens
    before the fold's clock starts; the problem is left as it was.

    ``share``: ``"all"``; ``"helper"``, the kernels a first run compiles in its helper
    process (:func:`_contact_helper_share`); ``"own"``, the others."""
    c = problem.contact
    X, Q = problem._centreline(guess, 0.0)
    far = problem.N // 2
    moved = X.copy()
    offset = np.array([0.5 * c.geometry.largest, 0.0, 0.0])
    moved[far] = X[0] + offset
    moved[(far + 1) % problem.N] = X[1] + offset
    pairs = np.array([[0, far]], dtype=np.int64)
    factor = c.factors(pairs)
    if share in ("all", "own"):
        c.values(moved, Q, pairs, factor)
        c.gaps(moved, Q, pairs, factor)
        _, _, indices, indptr, _, _, _ = problem._pattern  # the union of the ring's and the pairs' patterns
        no_extra = np.zeros(1, dtype=np.int64)
        _, u_indices, elastic_map, extra_map = union_pattern(indptr, indices, no_extra, no_extra)
        sum_into_union(extra_map[no_extra], np.zeros(1), elastic_map, np.zeros(len(elastic_map)), len(u_indices))
        c.partners(moved, c.geometry.largest)
    if share in ("all", "helper"):
        c.assemble(moved, Q, pairs, factor, problem.free_index, np.zeros_like(problem._grad),
                   np.zeros_like(problem._grad), np.zeros_like(problem._jt))
        c.candidates(moved)
        c.candidates(moved)  # the second search filters the Verlet list of the first
        c.crosses(X, moved)
        c.admissible_fraction(X, Q, moved)


def _load_kernels(problem: DiscreteRingProblem, guess: np.ndarray, stability: bool, helper) -> None:
    """Load (or, on a first run, compile) the kernels a fold runs, before its clock starts:
    assembly (the second evaluation sums into the known pattern), the factorisation, with
    ``stability`` the eigenvalues, and the contact kernels; ``helper`` (or ``None``) is the
    process of :func:`_start_compile_helper`, whose share loads from the cache once it is done."""
    problem.evaluate(guess, 0.0)
    first = problem.evaluate(guess, 0.0)
    if helper is not None and problem.contact is None:
        helper.join()  # the banded solver's kernels, now in the cache
    load_kernels(first, guess)
    if stability:
        lowest_eigenvalues(first.jac_x)
    if problem.contact is not None:
        _load_contact_kernels(problem, guess, share="own" if helper is not None else "all")
        if helper is not None:
            helper.join()
            _load_contact_kernels(problem, guess, share="helper")  # from the cache the helper filled


def _start_compile_helper(contact: bool):
    """On a first run (kernels not in numba's cache), a helper process compiling part of them
    meanwhile (:func:`ringfold.workers.start_helper`): with contact, the contact kernels of
    :func:`_contact_helper_share`; without, the banded solver's (about half of each fold's
    compile); ``None`` when the cache holds them or no second core is free."""
    if contact:
        from .contact import closing_fraction, contact_assemble, motion_crosses

        return start_helper(f"{__name__}:_contact_helper_share", (contact_assemble, motion_crosses, closing_fraction))
    return start_helper("ringfold.banded:load_kernels", (banded._fill_lower_band, banded._narrowest_order,
                                                          banded._fill_lower_segment))


def _contact_helper_share() -> None:
    """A first contact fold's helper process (:func:`ringfold.workers.start_helper`): the
    contact Hessian, the crossing test and the step guard, compiled on a small circle
    (whose deployed shape has no pair in reach, so that the contact values are left to the
    fold's own process, with the ring's kernels and the banded solver)."""
    problem = DiscreteRingProblem(CircleRing(), 1.0, 1.0, 1e3, DEROptions(nodes=24, contact=True), Section())
    _load_contact_kernels(problem, problem.deployed_guess(), share="helper")


def deployed_state(problem: DiscreteRingProblem, guess: np.ndarray, settings: ContinuationSettings) -> np.ndarray:
    """The deployed equilibrium (``theta = 0``) of a ring whose rest shape is not its flat, closed one.

    The flat, closed ring is the equilibrium of rest curvatures equal to its own; the rest
    curvatures are moved from those to the ring's (``Kbar = Kbar_flat + mu (Kbar_rest -
    Kbar_flat)``, ``mu`` from 0 to 1) and Newton follows the equilibrium, from the last
    one, in steps that halve where it fails. Returns the unknowns; if the homotopy stalls,
    the last equilibrium reached and the fold's own start solve will say why it fails.
    """
    from ..continuation import newton
    from . import _kernels as K

    rest = problem.Kbar
    flat = K.vertex_curvatures(problem.Qbar, problem.wrap)
    mu, step, u = 0.0, 1.0 / DEPLOY_STEPS, guess
    try:
        while mu < 1.0 and step >= 1.0 / 1024:
            target = min(1.0, mu + step)
            problem.Kbar = flat + target * (rest - flat)
            out = newton(problem, u, 0.0, tolerance=settings.tolerance, step_tolerance=settings.step_tolerance,
                         max_iterations=2 * settings.max_iterations, patient=True)
            if out.converged:
                mu, u = target, out.x
                step = min(2.0 * step, 1.0 / DEPLOY_STEPS)
            else:
                step *= 0.5
    finally:
        problem.Kbar = rest
    return u


def solve(ring: Ring, section: Section, material: Material, loading: Loading, options: DEROptions,
          continuation: ContinuationSettings | None, progress: Callable[[float], None] | None = None) -> FoldResult:
    """Fold ``ring`` with the full-ring discrete rod; see :func:`ringfold.fold`."""
    stiffness = Stiffness(section, material)
    k_s = options.stretch_stiffness or stretch_stiffness_bar(ring, section, material, stiffness)
    helper = _start_compile_helper(contact=options.contact is not None)
    try:
        problem = DiscreteRingProblem(ring, stiffness.alpha, stiffness.beta, k_s, options, section,
                                      loads=loading.loads)
        guess = problem.deployed_guess()
        _load_kernels(problem, guess, options.stability, helper)
    except BaseException:
        if helper is not None:
            helper.stop()
        raise
    parameter = "theta" if loading.loads is None else "lambda"
    settings = continuation or DEFAULT_CONTINUATION
    start = time.perf_counter()
    if not ring.stress_free:
        guess = deployed_state(problem, guess, settings)
    if problem.contact is None:
        branch = continue_branch(problem, guess, 0.0, loading.theta_end, settings, progress, parameter_name=parameter)
        renumberings = 0
    else:
        branch, renumberings = _follow_with_contact(problem, guess, loading.theta_end, settings, progress, parameter)
    p = len(branch)
    N = problem.N
    points = np.empty((p, N, 3))
    frames = np.empty((p, N, 3, 3))
    curvature = np.empty((p, N, 3))
    qnorm_err = np.empty(p)
    eigs = np.full((p, 3), np.nan)
    moments = np.empty((p, len(problem.loading_edges)))
    reactions = np.empty((p, len(problem.loads)))
    gauge = np.empty(p)
    reports = []
    for i, (canonical, th) in enumerate(zip(branch.x, branch.lam)):
        u = problem.from_canonical(canonical)  # the unknowns in the problem's current numbering
        J = problem.evaluate(u, th).jac_x
        if options.stability and problem.contact_active and problem.needs_renumbering():
            # contact couples edges far apart in this numbering (further than a banded
            # Cholesky serves): the eigenvalues (which no numbering changes) from the
            # Hessian renumbered for this configuration, kept for the next points while it
            # serves them
            u = problem.reorder(u, th)
            J = problem.evaluate(u, th).jac_x
        moments[i] = problem.last_loading_moments(th)
        reactions[i] = problem.last_reactions(th)
        gauge[i] = problem.last_gauge_reaction()
        if problem.contact is not None:
            reports.append(problem.contact_report(u, th, evaluated=True))
        X, F, kap, _, qn = problem.nodes_and_frames(u, th)
        points[i], frames[i], curvature[i] = X, F, kap
        qnorm_err[i] = float(np.max(np.abs(qn - 1.0)))
        if options.stability:
            eigs[i] = lowest_eigenvalues(J)
    problem.natural_ordering()
    # output nodes ordered by arc length from the first loading point
    s = (problem.s_nodes - ring.loading_points[0].s) % ring.length
    order = np.argsort(s, kind="stable")
    s = s[order]
    model_data = {"loading_moments": moments, "lowest_eigenvalues": eigs, "unknowns": branch.x,
                  "edge_lengths_bar": problem.ell, "nodes": N, "stretch_stiffness_bar": k_s,
                  "load_prescribed": np.array([problem.prescribed_values(th) for th in branch.lam]).reshape(p, -1),
                  "load_reactions_bar": reactions, "gauge_reactions_bar": gauge}
    if problem.contact is not None:
        model_data.update(_contact_data(problem, branch, reports, order, s, renumberings))
    wall = time.perf_counter() - start
    return result_from_branch(
        branch, model=Model.DER, ring=ring, section=section, material=material, loading=loading, options=options,
        continuation=settings, stiffness=stiffness, wall_seconds=wall, node_s=s, points=points[:, order] * ring.R0,
        frames=frames[:, order], curvature_bar=curvature[:, order], frame_error=qnorm_err,
        lowest_eigenvalue=eigs[:, 0], model_data=model_data,
    )


def _restart_index(branch: Branch, sense: float, last: int) -> int:
    """The last point at or before ``last`` that moves in the direction ``sense`` with at
    least :data:`RESTART_TANGENT` of the piece's largest ``|dtheta/ds|`` and is converged
    to :data:`RESTART_RESIDUAL` (the restart corrects it at fixed ``theta`` first, where
    Newton next to a barrier has little room); 0 (the piece's start) if none."""
    tl = sense * branch.tangent_lam[:last + 1]
    ok = (tl > 0.0) & (tl >= RESTART_TANGENT * max(float(tl.max()), 0.0))
    ok &= branch.residual_norm[:last + 1] <= RESTART_RESIDUAL
    ok = np.flatnonzero(ok)
    return int(ok[-1]) if len(ok) else 0


def _follow_with_contact(problem: DiscreteRingProblem, guess: np.ndarray, theta_end: float,
                         settings: ContinuationSettings, progress: Callable[[float], None] | None,
                         parameter: str = "theta"):
    """:func:`continue_branch` in pieces, for a problem with contact.

    A piece ends, and the next starts from one of its points, when

    - the problem asks for its edges to be renumbered (the piece stops with a step that
      became too small): renumber and restart at the last point that moves the way the
      piece was going;
    - an accepted point's residual exceeds :data:`RESIDUAL_LIMIT` (the engine accepts a
      Newton iteration that stagnates; next to a barrier that can be far from converged),
      or the steps became too small: drop the point (the last :data:`STEP_BACK` points)
      and what follows, and restart at the last good point with :data:`CAREFUL_STEPS`
      steps :data:`CAREFUL_FACTOR` times smaller (smaller again if that fails too), then
      with the normal steps;
    - the path folds back past the piece's start (``TURNED_BACK`` at a turning point in
      ``theta``): continue from there in the other direction, towards ``theta = 0``, and
      after the next turning point forward again.

    Returns the joined branch (unknowns in the natural numbering, the problem left in it)
    and the number of renumberings.
    """
    def accepted(fraction: float) -> None:
        problem.accept()  # the last evaluated configuration is the accepted point
        if progress is not None:
            progress(fraction)

    pieces = []
    x0, lam0, sense = guess, 0.0, 1.0
    run = settings
    steps_left = settings.max_steps
    margin = 1.0
    renumberings = careful = 0
    status, message = None, ""
    problem.guard = problem.watch = True
    try:
        for _ in range(MAX_PIECES):
            branch = continue_branch(problem, x0, lam0, theta_end if sense > 0 else 0.0, run, accepted,
                                     parameter_name=parameter)
            numbering = problem.free_dofs.copy()
            x_next = None
            bad = np.flatnonzero(branch.residual_norm > RESIDUAL_LIMIT)
            stuck = branch.status is Status.STEP_TOO_SMALL and not problem.reorder_requested and len(branch) > 1
            if not len(branch):  # the restart point itself failed
                if problem.reorder_requested and renumberings < MAX_RENUMBERINGS and pieces:
                    margin *= 2.0
                    x0 = problem.reorder(x0, lam0, margin)
                    renumberings += 1
                    problem.reset_reference(x0, lam0)
                    continue
                status, message = branch.status, branch.message
                break
            good = int(bad[0]) - 1 if len(bad) and bad[0] > 0 else len(branch) - 1
            if problem.reorder_requested and branch.status is Status.STEP_TOO_SMALL:
                i = _restart_index(branch, sense, good)
                pieces.append((branch, numbering, i + 1))
                if renumberings == MAX_RENUMBERINGS:
                    status, message = branch.status, f"{branch.message} (after {renumberings} renumberings)"
                    break
                # no progress since the last renumbering: widen the graph that numbers the edges
                margin = 2.0 * margin if i == 0 else 1.0
                x_next = problem.reorder(branch.x[i], float(branch.lam[i]), margin)
                renumberings += 1
            elif (len(bad) and bad[0] > 0) or stuck:
                # the last good point, a few points back from a failure (the points just
                # before a Newton failure are often the least converged)
                i = _restart_index(branch, sense, good if len(bad) else max(good - STEP_BACK, 0))
                pieces.append((branch, numbering, i + 1))
                careful += 1
                if careful > MAX_CAREFUL:
                    status = Status.STEP_TOO_SMALL
                    where = float(branch.lam[bad[0]] if len(bad) else branch.lam[-1])
                    message = (f"{branch.message if stuck else 'Newton stagnated'} near {parameter} = {where:.6g}, "
                               f"also with steps {CAREFUL_FACTOR ** MAX_CAREFUL:g} times the normal ones")
                    break
            elif careful and branch.status is Status.MAX_STEPS:
                i = len(branch) - 1  # past the difficult stretch: normal steps again
                pieces.append((branch, numbering, i + 1))
                careful = 0
                if branch.tangent_lam[i] * sense < 0.0:  # it went round a fold: go on the way it goes
                    sense = -sense
            elif branch.status is Status.TURNED_BACK and (lam0 > 0.0 or sense < 0) and len(branch) > 1:
                i = len(branch) - 1
                pieces.append((branch, numbering, i + 1))
                sense = -sense
            else:
                pieces.append((branch, numbering, len(branch)))
                if sense < 0 and branch.status is Status.COMPLETED:  # folded back all the way to the flat ring
                    status, message = Status.TURNED_BACK, "the branch turned back to theta = 0"
                break
            steps_left -= i
            x0 = branch.x[i] if x_next is None else x_next
            lam0 = float(branch.lam[i])
            problem.reset_reference(x0, lam0)
            if steps_left < 1:
                status, message = Status.MAX_STEPS, f"stopped after {settings.max_steps} steps at {parameter} = {lam0:.6g}"
                break
            if careful:
                factor = CAREFUL_FACTOR ** careful
                run = dataclasses.replace(settings, max_step=settings.max_step * factor,
                                          max_lam_step=settings.max_lam_step * factor,
                                          initial_step=min(settings.initial_step, settings.max_step * factor),
                                          max_steps=min(CAREFUL_STEPS, steps_left))
            else:
                step = float(branch.s[i] - branch.s[i - 1]) if i > 0 else settings.initial_step
                # renumbered where a contact sets in, the path turns sharply: its steps are cut
                # there and regrow as after any cut in one piece (the largest step carried on)
                reference = float(np.max(np.diff(branch.s[:i + 1]))) if x_next is not None and i > 0 else 0.0
                run = dataclasses.replace(settings, initial_step=min(max(step, settings.min_step), settings.max_step),
                                          max_steps=steps_left, reference_step=reference)
        else:
            status, message = Status.MAX_STEPS, f"the path was cut into more than {MAX_PIECES} pieces"
    finally:
        problem.guard = problem.watch = False
    if status is None and pieces and pieces[-1][0].status is not Status.COMPLETED:
        status, message = pieces[-1][0].status, pieces[-1][0].message  # the last piece failed
    if status is not None and status is not Status.COMPLETED and problem.pressed_at is not None:
        message = (f"{message}; the loading presses strands into each other there (it would bring them closer "
                   f"than their contact distance; last refused at {parameter} = {problem.pressed_at:.6g}): the contact "
                   "blocks it, as it would block a prescribed displacement that pushes one strand into another")
    problem.natural_ordering()
    return _joined(pieces, problem, status, message), renumberings


def _joined(pieces, problem: DiscreteRingProblem, status: Status | None = None, message: str = "") -> Branch:
    """One branch from the kept parts of the pieces (each restarts at the previous one's
    last kept point, which it repeats), unknowns and tangents in the natural numbering;
    the status and message of the last piece unless given.

    The special points are found again on the joined columns, by the engine's rule (a
    sign change of ``dtheta/ds`` is a turning point, located on the cubic Hermite
    ``theta(s)``; else a sign change of ``det R_x`` a branch point): a restarted piece
    recomputes ``det R_x`` at its start, whose sign next to a singular Jacobian need not
    be the one the previous piece recorded there.
    """
    canonical = problem.canonical_dofs
    size = 7 * problem.N
    cols: dict[str, list] = {k: [] for k in ("lam", "s", "x", "tx", "tl", "obs", "obs_ds", "det", "it", "res")}
    s_offset = 0.0
    evaluations = 0
    pieces = [piece for piece in pieces if len(piece[0])] or pieces[:1]
    for n, (br, numbering, keep) in enumerate(pieces):
        first = 0 if n == 0 else 1
        keep = max(keep, first) if len(br) else 0
        sl = slice(first, keep)

        def natural(v, numbering=numbering):
            full = np.zeros((v.shape[0], size))
            full[:, numbering] = v
            return full[:, canonical]

        cols["lam"].append(br.lam[sl])
        cols["s"].append(br.s[sl] + s_offset)
        cols["x"].append(natural(br.x[sl]))
        cols["tx"].append(natural(br.tangent_x[sl]))
        cols["tl"].append(br.tangent_lam[sl])
        cols["obs"].append(br.observables[sl])
        cols["obs_ds"].append(br.observables_ds[sl])
        cols["det"].append(br.det_sign[sl])
        cols["it"].append(br.iterations[sl])
        cols["res"].append(br.residual_norm[sl])
        evaluations += br.evaluations
        if keep:
            s_offset += float(br.s[keep - 1])
    last = pieces[-1][0]
    lam, arc, tl = np.concatenate(cols["lam"]), np.concatenate(cols["s"]), np.concatenate(cols["tl"])
    det = np.concatenate(cols["det"])
    special = []
    for i in range(len(lam) - 1):
        h = arc[i + 1] - arc[i]
        if tl[i] * tl[i + 1] < 0.0:
            ma, mb = tl[i] * h, tl[i + 1] * h
            roots = hermite_stationary_points(lam[i], lam[i + 1], ma, mb, imag_tol=1e-12)
            u = roots[0] if roots else ma / (ma - mb)
            special.append(SpecialPoint(SpecialPointKind.TURNING_POINT, i, float(arc[i] + u * h),
                                        float(hermite(lam[i], lam[i + 1], ma, mb, u))))
        elif det[i] != det[i + 1]:
            special.append(SpecialPoint(SpecialPointKind.BRANCH_POINT, i, float(arc[i] + 0.5 * h),
                                        float(0.5 * (lam[i] + lam[i + 1]))))
    parity = (np.concatenate([[0], np.cumsum(det[1:] != det[:-1])]) % 2).astype(int) if len(det) else det
    return Branch(lam=lam, s=arc, x=np.concatenate(cols["x"]), tangent_x=np.concatenate(cols["tx"]), tangent_lam=tl,
                  observables=np.concatenate(cols["obs"]), observables_ds=np.concatenate(cols["obs_ds"]),
                  det_sign=det, stability_parity=parity, iterations=np.concatenate(cols["it"]),
                  residual_norm=np.concatenate(cols["res"]), special_points=special,
                  status=last.status if status is None else status, message=message if status is not None
                  else last.message, evaluations=evaluations)


def _contact_data(problem: DiscreteRingProblem, branch: Branch, reports: list, order: np.ndarray,
                  node_s: np.ndarray, renumberings: int) -> dict:
    """The ``contact_*`` entries of ``model_data`` (see the module docstring) from the
    :class:`ContactReport` of every path point."""
    p, N = len(branch), problem.N
    inverse = np.empty(N, dtype=np.int64)
    inverse[order] = np.arange(N)
    count = np.zeros(p, dtype=np.int64)
    min_gap = np.full(p, np.inf)
    energy = np.zeros(p)
    forces = np.zeros((p, N, 3))
    report = None
    for i, report in enumerate(reports):
        count[i] = len(report.active_pairs)
        min_gap[i] = report.min_gap
        energy[i] = report.energy
        forces[i] = report.forces[order]
    geometry = problem.contact.geometry
    _, factors = problem.contact.deployed_pairs
    out = {"contact_pairs": count, "contact_min_gap": min_gap, "contact_energy_bar": energy,
           "contact_forces_bar": forces,
           "contact_distance_bar": np.array([geometry.in_plane, geometry.out_of_plane]),
           "contact_barrier_width": geometry.width, "contact_force_scale": geometry.force_scale,
           "contact_renumberings": renumberings, "contact_reduced_pairs": int(np.sum(factors > 0)),
           "contact_left_out_pairs": int(np.sum(factors == 0))}
    touching = np.zeros(0, dtype=np.int64) if report is None else np.flatnonzero(report.gaps < geometry.width)
    pairs = report.pairs[touching] if report is not None else np.zeros((0, 2), dtype=np.int64)
    closest = report.closest[touching] if report is not None else np.zeros((0, 2))
    separation = np.zeros((len(pairs), 3))
    arc = np.zeros((len(pairs), 2))
    if len(pairs):
        X = problem.full_vector(branch.x[-1], float(branch.lam[-1])).reshape(N, 7)[:, :3]
        j, k = pairs[:, 0], pairs[:, 1]
        pa = X[j] + closest[:, :1] * (X[(j + 1) % N] - X[j])
        pb = X[k] + closest[:, 1:] * (X[(k + 1) % N] - X[k])
        separation = pb - pa
        L = problem.ring.length
        ends = []
        for e, t in ((j, closest[:, 0]), (k, closest[:, 1])):
            a, b = node_s[inverse[e]], node_s[inverse[(e + 1) % N]]
            ends.append((a + t * ((b - a) % L)) % L)
        arc = np.stack(ends, axis=1)
    out.update({"contact_end_pairs": inverse[pairs] if len(pairs) else np.zeros((0, 2), dtype=np.int64),
                "contact_end_gaps": report.gaps[touching] if report is not None else np.zeros(0),
                "contact_end_stacking": report.stacking[touching] if report is not None else np.zeros(0),
                "contact_end_separation_bar": separation, "contact_end_s": arc})
    return out
