"""The symmetric rod model's states: unloaded equilibria on its branches (SPEC 3, 8).

Contract: :func:`rod_states` computes the bifurcation diagram of the quarter-ring
folding problem in ``theta`` (:func:`ringfold.branching.bifurcation_diagram`: the
folding path and every branch switched from it), takes the zeros of the moment on every
branch as states (:mod:`ringfold.states.branches`), rebuilds each as a whole ring and
orders them along the branches for the barriers.

The quarter model sees only configurations with the ring's two mirror symmetries: its
branches are the symmetric ones, its states the symmetric states, and its stability is
that against symmetric perturbations. On the folding path the stability index under
angle control is the parity of the determinant's sign changes from the flat start (a
minimum), and a state is stable for the free ring when that index is the start's and
``dM/dtheta > 0`` (SPEC 8); on switched branches the index has no reference here, and
the stability is left undecided (the full-ring model decides it).
"""

from __future__ import annotations

import math

import numpy as np

from ..branching import BranchingSettings, bifurcation_diagram
from ..continuation import ContinuationSettings
from ..results import FoldResult, Model
from ..rod import _kernels as K
from ..rod.model import QuarterRodProblem
from ..rod.options import RodOptions
from ..rod.solve import full_ring
from ..section import Material, Section, Stiffness
from .branches import PATH_STABILITY, states_on_diagram
from .state import state_configuration

__all__ = ["ROD_STABILITY", "rod_state_result", "rod_states"]

#: What the rod model's stability means.
ROD_STABILITY = ("symmetric rod model: " + PATH_STABILITY + "; symmetric perturbations only")


def rod_state_result(problem: QuarterRodProblem, x: np.ndarray, theta: float, ring, section: Section,
                     material: Material, options: RodOptions, stiffness: Stiffness) -> FoldResult:
    """A one-point :class:`FoldResult` of the quarter solution ``x`` at ``theta`` (the whole ring)."""
    ev = problem.evaluate(x, theta)
    states = problem.states(x)[None]
    node_s_quarter, _ = problem.node_layout()
    s, points, frames, curvature = full_ring(states, node_s_quarter, ring.R0)
    frame_error = float(np.abs(np.linalg.norm(states[:, :, K.Q_SLICE], axis=2) - 1.0).max())
    return state_configuration(model=Model.ROD, ring=ring, section=section, material=material, options=options,
                               stiffness=stiffness, theta=theta, moment_bar=float(ev.observables[0]),
                               energy_bar=float(ev.observables[1]), residual=float(np.max(np.abs(ev.residual))),
                               frame_error=frame_error, node_s=s, points=points[0], frames=frames[0],
                               curvature_bar=curvature[0], model_data={"unknowns": x[None]})


def rod_states(ring, section: Section = Section(), material: Material = Material(), *,
               options: RodOptions = RodOptions(), continuation: ContinuationSettings | None = None,
               branching: BranchingSettings = BranchingSettings(max_branches=12, max_depth=2)):
    """The symmetric states of ``ring`` on the rod model's branches.

    Returns
    -------
    states : list of BranchState
        In the order of the branches and of the arclength along each.
    barriers : list of (BranchState, BranchState, float, float)
        Consecutive states along a branch: ``(start, end, height, peak)``.
    diagram : BifurcationDiagram
    notes : list of str
    """
    stiffness = Stiffness(section, material)
    problem = QuarterRodProblem(ring, stiffness.alpha, stiffness.beta, options)
    settings = continuation or ContinuationSettings()
    diagram = bifurcation_diagram(problem, problem.deployed_guess(), 0.0, (0.0, math.pi), settings, branching,
                                  parameter_name="theta")
    found, barriers = states_on_diagram(
        problem, diagram, Model.ROD, ROD_STABILITY,
        lambda x, theta: rod_state_result(problem, x, theta, ring, section, material, options, stiffness))
    notes = [f"rod model: {len(diagram.branches)} symmetric branch(es), {len(diagram.branch_points)} branch point(s) "
             f"in theta in [0, pi] ({diagram.message}); it sees only states with the ring's two mirror symmetries"]
    return found, barriers, diagram, notes
