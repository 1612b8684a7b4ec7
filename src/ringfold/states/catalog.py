"""The state catalog of one ring: every state the models find, each distinct state once.

Contract: :func:`state_catalog` runs the searches of the models asked for (the symmetric
rod model's branches, :mod:`ringfold.states.rod`; the full-ring model's branches,
seeds and deflation, :mod:`ringfold.states.der`), merges the states that are one
physical state up to the ring's symmetries (:func:`ringfold.states.state.same_state`),
keeping every route that reached it and, where both models found it, the full-ring
model's stability (its Hessian sees every perturbation) and both energies, and maps the
barriers along the branches onto the merged states.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

from ..fold import applicable_models
from ..results import Model
from ..section import Material, Section
from .state import Barrier, Stability, State, StateCatalog, same_state

__all__ = ["merge_states", "state_catalog"]

#: Energies of one state by the two models agree to the full-ring model's discretization
#: (2e-3 at 120 nodes on the source study's rings); states closer than this are merged.
CROSS_MODEL_ENERGY_RTOL = 5e-3


def merge_states(found: list[tuple[State, object]], *, energy_rtol: float = 1e-4) -> tuple[list[State], dict[int, int]]:
    """Distinct states of ``found`` (``(state, tag)`` pairs), and the map found index -> distinct index.

    Two states of one model are merged at ``energy_rtol``, of two models at
    :data:`CROSS_MODEL_ENERGY_RTOL`; a merged state keeps the full-ring model's
    configuration and stability when it has one, and every ``found_by``.
    """
    distinct: list[State] = []
    index: dict[int, int] = {}
    for k, (state, _) in enumerate(found):
        for j, other in enumerate(distinct):
            rtol = energy_rtol if other.model is state.model else CROSS_MODEL_ENERGY_RTOL
            if same_state(state, other, energy_rtol=rtol):
                keep, add = (state, other) if (state.model is Model.DER and other.model is not Model.DER) else \
                    (other, state)
                routes = keep.found_by + tuple(r for r in add.found_by if r not in keep.found_by)
                energies, stabilities = keep.model_energies, keep.model_stabilities
                if add.model not in dict(energies):
                    energies += ((add.model, add.energy_bar),)
                    stabilities += ((add.model, add.stability),)
                distinct[j] = replace(keep, found_by=routes, model_energies=energies, model_stabilities=stabilities)
                index[k] = j
                break
        else:
            index[k] = len(distinct)
            distinct.append(state)
    return distinct, index


def state_catalog(ring, section: Section = Section(), material: Material = Material(), *,
                  models: tuple[Model, ...] | None = None, der_nodes: int | None = None, seeds: bool = True,
                  max_loops: int = 5, der_branches: bool | None = None) -> StateCatalog:
    """The catalog of ``ring``'s states (see the module docstring).

    Parameters
    ----------
    models
        Which models search (default: those that apply, rod first).
    der_nodes
        Nodes of the full-ring model (default :data:`ringfold.states.der.STATE_NODES`
        per layer).
    seeds
        Also search the full-ring model from seeds (multiply-covered loops, the inverted
        ring) with deflation, not only along its branches.
    max_loops
        Largest loop count of the seeds.
    der_branches
        Also follow the full-ring model's folding path and its switched branches, and take
        their zeros of the moment as seeds (default: only when the rod model does not
        apply; where it does, its branches give the symmetric states, and the full ring's
        folding path of a symmetric ring has no branch points on the source study's rings).
    """
    t0 = time.perf_counter()
    models = tuple(Model(m) for m in (models or applicable_models(ring)))
    found: list[tuple[State, object]] = []
    raw_barriers = []
    notes: list[str] = []
    rod_found = []
    if Model.ROD in models:
        from .rod import rod_states

        rod_found, barriers, _, rod_notes = rod_states(ring, section, material)
        found += [(b.state, b) for b in rod_found]
        raw_barriers += [(a, b, height, peak, a.branch) for a, b, height, peak in barriers]
        notes += rod_notes
    if Model.DER in models:
        from .der import der_branch_states, der_states

        extra = []
        branch_found, branch_barriers = [], []
        if der_branches if der_branches is not None else Model.ROD not in models:
            branch_found, branch_barriers, _, branch_notes = der_branch_states(ring, section, material)
            notes += branch_notes
            extra += [(f"the full-ring path's state '{b.state.label}' (branch {b.branch}, theta = "
                       f"{b.state.theta:.4f})", b.state.configuration) for b in branch_found]
        # the rod model's states seed the full ring too: it confirms them and decides their
        # stability against every perturbation, not only the symmetric ones
        extra += [(f"the rod model's state '{b.state.label}'", b.state.configuration) for b in rod_found]
        search = der_states(ring, section, material, nodes=der_nodes, seeds=seeds, max_loops=max_loops,
                            extra_seeds=extra)
        found += [(d.state, d) for d in search.states]
        notes += search.notes
        # a zero of the moment on a full-ring branch stands for the free-ring state it refined
        # to; one whose refinement failed stays as found on the branch (its mesh, its
        # stability from the path)
        refined = {}
        for b, d in zip(branch_found, search.from_extra[:len(branch_found)]):
            refined[id(b)] = d if d is not None else b
            if d is None:
                found.append((b.state, b))
                notes.append(f"full-ring model: the branch state '{b.state.label}' (theta = {b.state.theta:.4f}) "
                             "did not refine on the finer mesh of the states; it is listed as found on the branch")
        for start, end, height, peak in branch_barriers:
            a, b = refined.get(id(start)), refined.get(id(end))
            if a is not None and b is not None:  # heights from the branch's own energies
                raw_barriers.append((a, b, height, peak, start.branch))
    distinct, index = merge_states(found)
    where = {id(tag): index[k] for k, (_, tag) in enumerate(found)}
    order = sorted(range(len(distinct)), key=lambda j: distinct[j].energy_bar)
    rank = {j: r for r, j in enumerate(order)}
    barriers: dict[tuple[int, int], Barrier] = {}
    for start, end, height, peak, branch in raw_barriers:
        a, b = rank[where[id(start)]], rank[where[id(end)]]
        if a == b or not math.isfinite(height) or distinct[order[a]].stability is Stability.UNSTABLE:
            continue  # a barrier is a climb out of a (possibly) stable state
        # the peak is at least the state's energy; the path's interpolation may leave it 1e-6 below
        candidate = Barrier(a, b, max(0.0, float(height)), float(peak), int(branch))
        if (a, b) not in barriers or candidate.height < barriers[(a, b)].height:
            barriers[(a, b)] = candidate
    stable = sum(1 for s in distinct if s.stability is Stability.STABLE)
    notes.append(f"{len(distinct)} distinct state(s), {stable} stable")
    return StateCatalog(ring, section, material, tuple(distinct[j] for j in order), tuple(barriers.values()),
                        tuple(notes), time.perf_counter() - t0)
