"""The full-ring model's states: seeds, deflated Newton and the free ring's Hessian (SPEC 5, 8).

Contract: :func:`der_states` finds equilibria of the unloaded whole ring
(:class:`ringfold.der.free.FreeRingProblem`) from a family of seeds, each solved by
Newton's method and then again with every state found so far *deflated*
(:func:`ringfold.der.free.solve_state`), so that one seed can lead to several states and
known ones are not found twice. Seeds: the zeros of the moment on the full ring's own
folding branches (:func:`der_branch_states`: the folding path and the branches switched
from it, symmetry-breaking ones included), the planar rings whose in-plane curvature is the
natural one plus ``2 pi m / L`` (``m`` even: the deployed ring, the inverted ring, the
three- and five-loop rings: :func:`ringfold.der.free.shifted_curvature_seed`; odd ``m``
would change the class of the frames, which no deformation does: SPEC 8), and the
states other searches give (the rod model's, :mod:`ringfold.states.rod`). Every state
gets the lowest eigenvalues of the free ring's Hessian with the rigid motions removed
(:func:`ringfold.der.free.state_eigenvalues`): stable when the lowest is positive.

:func:`covered_circle_state` is the ``k``-covered circle of a circular ring (SPEC 8).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..branching import BranchingSettings, bifurcation_diagram
from ..der.free import (
    FreeRingProblem,
    configuration_from_curve,
    shifted_curvature_seed,
    solve_state,
    state_eigenvalues,
)
from ..der.model import DiscreteRingProblem
from ..der.options import DEROptions
from ..der.solve import DEFAULT_CONTINUATION, stretch_stiffness_bar
from ..geometry import CircleRing, Ring
from ..results import Model
from ..section import Material, Section, Stiffness
from .branches import PATH_STABILITY, states_on_diagram
from .state import Stability, State, state_configuration, state_shape

__all__ = [
    "DER_STABILITY",
    "PATH_NODES",
    "STATE_NODES",
    "DerSearch",
    "DerState",
    "covered_circle_state",
    "der_branch_states",
    "der_state",
    "der_states",
    "free_ring_problem",
]

#: Nodes per layer of the full-ring model for states: the discrete energy of a state
#: converges like ``N^-2`` and is 3e-3 low at 120 nodes on the three-covered circle; at
#: 960 it is 5e-5 (and 4e-4 on the convex hexagon c = 3, whose corners are sharp),
#: inside the 1e-3 the rod and full-ring energies must agree to.
STATE_NODES = 960

#: Nodes per layer of the full-ring model's folding branches (their states are refined
#: at :data:`STATE_NODES` as seeds).
PATH_NODES = 120

#: What the full-ring model's stability means.
DER_STABILITY = ("full-ring model: the lowest eigenvalues of the free ring's Hessian, rigid motions removed "
                 "(node 0 and edge 0 pinned), in the nodes' length metric; stable when all are positive")

#: Eigenvalues within this of zero (in the length metric; the soft modes of the source
#: study's rings are ~0.1) leave the stability undecided.
EIGENVALUE_FLOOR = 1e-6


@dataclass(frozen=True)
class DerState:
    """A state of the full-ring model and the unknowns it was found at."""

    state: State
    u: np.ndarray


def free_ring_problem(ring: Ring, section: Section, material: Material, nodes: int | None = None) -> FreeRingProblem:
    """The free ring of ``ring`` with ``nodes`` nodes (default :data:`STATE_NODES` per layer)."""
    stiffness = Stiffness(section, material)
    options = DEROptions(nodes=nodes or STATE_NODES * ring.layers, stability=False)
    return FreeRingProblem(ring, stiffness.alpha, stiffness.beta,
                           stretch_stiffness_bar(ring, section, material, stiffness), options)


def der_state(problem: FreeRingProblem, u: np.ndarray, section: Section, material: Material,
              found_by: tuple[str, ...]) -> State:
    """The :class:`State` of the free-ring equilibrium ``u`` (eigenvalues, shape, configuration)."""
    ring = problem.ring
    eigenvalues = state_eigenvalues(problem, u)
    basis = DER_STABILITY
    deciding = eigenvalues
    if isinstance(ring, CircleRing):
        # sliding the material along a circular ring changes no energy: a zero mode of every
        # state that is not itself a circle (where the slide is a rigid rotation)
        deciding = eigenvalues[np.abs(eigenvalues) > EIGENVALUE_FLOOR]
        if len(deciding) < len(eigenvalues):
            basis += "; the zero mode of sliding the material along the circular ring set aside"
    lowest = float(deciding[0]) if len(deciding) else math.nan
    if not math.isfinite(lowest) or abs(lowest) <= EIGENVALUE_FLOOR:
        stability = Stability.UNDECIDED
    else:
        stability = Stability.STABLE if lowest > 0.0 else Stability.UNSTABLE
    ev = problem.evaluate(u, 0.0)
    X, F, kap, _, qn = problem.nodes_and_frames(u, 0.0)
    s = (problem.s_nodes - ring.loading_points[0].s) % ring.length
    order = np.argsort(s, kind="stable")
    configuration = state_configuration(
        model=Model.DER, ring=ring, section=section, material=material, options=problem.options,
        stiffness=Stiffness(section, material), theta=math.nan, moment_bar=0.0, energy_bar=float(ev.observables[1]),
        residual=float(np.max(np.abs(ev.residual))), frame_error=float(np.max(np.abs(qn - 1.0))), node_s=s[order],
        points=X[order] * ring.R0, frames=F[order], curvature_bar=kap[order], lowest_eigenvalue=lowest,
        model_data={"unknowns": u[None], "pinned": problem.prescribed()[0][:7].copy(), "nodes": problem.N,
                    "natural_curvature_bar": (problem.Kbar[:, 0] / problem.lvor)[order]})
    return State(Model.DER, float(ev.observables[1]), stability, basis, tuple(float(v) for v in eigenvalues),
                 state_shape(configuration), configuration, found_by)


def der_branch_states(ring: Ring, section: Section = Section(), material: Material = Material(), *,
                      nodes: int = PATH_NODES, branching: BranchingSettings = BranchingSettings(max_branches=8,
                                                                                                  max_depth=1)):
    """The states on the full-ring model's folding branches: its folding path in ``theta``
    and every branch switched from it at a branch point (symmetry-breaking ones included).

    Returns ``(states, barriers, diagram, notes)`` as :func:`ringfold.states.rod.rod_states`
    does; the states are those of the path's mesh (``nodes``), to be refined as seeds of
    :func:`der_states`.
    """
    stiffness = Stiffness(section, material)
    options = DEROptions(nodes=nodes * ring.layers, stability=False)
    problem = DiscreteRingProblem(ring, stiffness.alpha, stiffness.beta,
                                  stretch_stiffness_bar(ring, section, material, stiffness), options)
    diagram = bifurcation_diagram(problem, problem.deployed_guess(), 0.0, (0.0, math.pi), DEFAULT_CONTINUATION,
                                  branching, parameter_name="theta")
    s_from_a = (problem.s_nodes - ring.loading_points[0].s) % ring.length
    order = np.argsort(s_from_a, kind="stable")

    def configuration(x, theta):
        ev = problem.evaluate(x, theta)
        X, F, kap, _, qn = problem.nodes_and_frames(x, theta)
        return state_configuration(
            model=Model.DER, ring=ring, section=section, material=material, options=options, stiffness=stiffness,
            theta=theta, moment_bar=float(ev.observables[0]), energy_bar=float(ev.observables[1]),
            residual=float(np.max(np.abs(ev.residual))), frame_error=float(np.max(np.abs(qn - 1.0))),
            node_s=s_from_a[order], points=X[order] * ring.R0, frames=F[order], curvature_bar=kap[order],
            model_data={"natural_curvature_bar": (problem.Kbar[:, 0] / problem.lvor)[order]})

    states, barriers = states_on_diagram(problem, diagram, Model.DER, "full-ring model: " + PATH_STABILITY,
                                         configuration)
    notes = [f"full-ring model: {len(diagram.branches)} branch(es), {len(diagram.branch_points)} branch point(s) in "
             f"theta in [0, pi] at {problem.N} nodes ({diagram.message})"]
    return states, barriers, diagram, notes


def _seeds(problem: FreeRingProblem, max_loops: int | None, extra: list[tuple[str, object]]):
    """``(label, full configuration)`` of every reachable seed (the planar loops up to
    ``max_loops``, none when it is ``None``, then ``extra``), and notes on the others."""
    notes = []
    seeds = []
    layers = problem.ring.layers
    for m in [] if max_loops is None else range(-max_loops - layers, max_loops - layers + 1):
        turning = layers + m
        z, _ = shifted_curvature_seed(problem, m)
        if problem.wrap_sign_of(z.reshape(problem.N, 7)[:, 3:]) < 0:
            continue  # the other class of frames: not reachable (SPEC 8); never a state of this ring
        what = ("the deployed ring" if m == 0 else "the inverted ring" if turning == -layers else
                f"the planar ring of turning number {turning}")
        seeds.append((f"{what} (natural curvature {m:+d} x 2 pi / L)", z))
    for label, configuration in extra:
        z, sign = configuration_from_curve(problem, configuration.node_s, configuration.points[0],
                                           configuration.frames[0], s_offset=problem.ring.loading_points[0].s)
        if sign < 0:
            notes.append(f"full-ring model: seed {label} has the other class of frames and was skipped")
            continue
        seeds.append((label, z))
    return seeds, notes


@dataclass(frozen=True)
class DerSearch:
    """What :func:`der_states` found: ``states`` (distinct equilibria of the search, in
    the order found), ``from_extra`` (for each extra seed, the state it converged to,
    found before or not, or ``None``), ``notes``."""

    states: tuple[DerState, ...]
    from_extra: tuple[DerState | None, ...]
    notes: tuple[str, ...]


def der_states(ring: Ring, section: Section = Section(), material: Material = Material(), *, nodes: int | None = None,
               seeds: bool = True, max_loops: int = 5, extra_seeds: list[tuple[str, object]] = (),
               deflations: int = 1) -> DerSearch:
    """The full ring's states from its seeds (see the module docstring).

    Parameters
    ----------
    nodes
        Nodes of the discrete ring (default :data:`STATE_NODES` per layer).
    seeds
        Use the shifted-curvature seeds (the planar loops up to ``max_loops``); without,
        only ``extra_seeds``.
    extra_seeds
        ``(label, configuration)``: states of other models or of the full ring's branches,
        as one-point fold results.
    deflations
        Extra solves of each seed with the states it led to deflated.
    """
    problem = free_ring_problem(ring, section, material, nodes)
    planned, notes = _seeds(problem, max_loops if seeds else None, list(extra_seeds))
    extra_labels = {label: k for k, (label, _) in enumerate(extra_seeds)}
    from_extra: list[DerState | None] = [None] * len(extra_seeds)
    found: list[DerState] = []
    failures = 0
    for label, z in planned:
        u0 = problem.pin(z)
        # deflation acts within one pinning (the unknowns of two pinnings are not comparable):
        # each seed deflates the states it led to itself; duplicates across seeds are merged
        # later, up to the ring's symmetries (ringfold.states.catalog)
        own: list[DerState] = []
        for round_ in range(1 + deflations):
            solution = solve_state(problem, u0, known=[d.u for d in own])
            if not solution.converged:
                failures += round_ == 0
                break
            how = f"Newton from {label}" + ("" if round_ == 0 else f", deflated ({round_} state(s) excluded)")
            state = der_state(problem, solution.u, section, material, (f"full-ring model: {how}",))
            own.append(DerState(state, solution.u))
        found += own
        if label in extra_labels and own:
            from_extra[extra_labels[label]] = own[0]
    notes.append(f"full-ring model: {len(planned)} seed(s) at {problem.N} nodes, {len(found)} equilibri"
                 f"{'um' if len(found) == 1 else 'a'} found" + (f", {failures} seed(s) did not converge" if failures
                                                               else ""))
    return DerSearch(tuple(found), tuple(from_extra), tuple(notes))


def covered_circle_state(ring: Ring, section: Section = Section(), material: Material = Material(), *,
                         covers: int = 3, nodes: int | None = None) -> State:
    """The ``covers``-times covered circle of the circular ``ring`` as a full-ring state.

    Raises
    ------
    ValueError
        When the ring cannot reach that cover (SPEC 8: a single-layer ring only odd
        covers, a double-layer one only even ones), or Newton does not converge.
    """
    problem = free_ring_problem(ring, section, material, nodes)
    z, _ = shifted_curvature_seed(problem, covers - ring.layers)
    if problem.wrap_sign_of(z.reshape(problem.N, 7)[:, 3:]) < 0:
        raise ValueError(f"a {ring.layers}-layer ring cannot reach the {covers}-covered circle (its frames would turn "
                         f"{'an even' if ring.layers % 2 else 'an odd'} number of times: a single-layer ring reaches only odd covers, a double-layer one only even covers)")
    solution = solve_state(problem, problem.pin(z))
    if not solution.converged:
        raise ValueError(f"the {covers}-covered circle did not converge: {solution.message}")
    return der_state(problem, solution.u, section, material, (f"full-ring model: the {covers}-covered circle",))
