"""Fold a ring with the full-ring discrete rod (SPEC 5): path, stability, configurations.

Contract: follow :class:`~ringfold.der.model.DiscreteRingProblem` from the flat ring to
``theta_end`` with the shared continuation engine (sparse Jacobians), compute the lowest
eigenvalues of the constrained Hessian at every accepted point, and return the same
:class:`~ringfold.results.FoldResult` as every model.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import scipy.sparse
import scipy.sparse.linalg

from ..continuation import ContinuationSettings, continue_branch
from ..geometry import Ring
from ..results import FoldResult, Loading, Model, result_from_branch
from ..section import Material, Section, Stiffness
from .model import DiscreteRingProblem
from .options import DEROptions

__all__ = ["DEFAULT_CONTINUATION", "lowest_eigenvalues", "solve"]

#: Newton tolerances of the discrete ring: its Hessian spans the stiff stretching
#: (``EA R0^2 / GJ ~ 1e6`` over edges of ~0.03 R0) to the soft bending, so the residual's
#: round-off floor is ~1e-8; Newton also stops once its update is below 1e-10.
DEFAULT_CONTINUATION = ContinuationSettings(tolerance=1e-7, step_tolerance=1e-10, target_iterations=5,
                                            max_iterations=12, max_tangent_angle=0.3, max_step=5.0)


def lowest_eigenvalues(J, k: int = 3, shift: float = -1e-3) -> np.ndarray:
    """The ``k`` eigenvalues of the symmetric sparse ``J`` nearest to ``shift`` (sorted).

    Shift-invert Lanczos about a shift just below zero: the soft, physical modes of the
    ring (eigenvalues ~1e-2 in normalized units at the default mesh) are found first;
    a negative one marks an unstable direction under angle control.
    """
    n = J.shape[0]
    shifted = (J - shift * scipy.sparse.identity(n, format="csc")).tocsc()
    try:
        lu = scipy.sparse.linalg.splu(shifted, permc_spec="NATURAL", diag_pivot_thresh=0.1)
        op = scipy.sparse.linalg.LinearOperator((n, n), matvec=lu.solve, dtype=float)
        vals = scipy.sparse.linalg.eigsh(J, k=min(k, n - 2), sigma=shift, OPinv=op, which="LM", tol=1e-6,
                                         return_eigenvectors=False, maxiter=5000)
    except (scipy.sparse.linalg.ArpackNoConvergence, RuntimeError):
        return np.full(k, np.nan)
    return np.sort(vals)


def stretch_stiffness_bar(ring: Ring, section: Section, material: Material, stiffness: Stiffness) -> float:
    """``EA R0^2 / GJ`` of the strip (``A = t h``)."""
    EA = material.youngs_modulus * section.thickness * section.height
    return EA * ring.R0**2 / stiffness.GJ


def solve(ring: Ring, section: Section, material: Material, loading: Loading, options: DEROptions,
          continuation: ContinuationSettings | None, progress: Callable[[float], None] | None = None) -> FoldResult:
    """Fold ``ring`` with the full-ring discrete rod; see :func:`ringfold.fold`."""
    stiffness = Stiffness(section, material)
    k_s = options.stretch_stiffness or stretch_stiffness_bar(ring, section, material, stiffness)
    problem = DiscreteRingProblem(ring, stiffness.alpha, stiffness.beta, k_s, options)
    settings = continuation or DEFAULT_CONTINUATION
    guess = problem.deployed_guess()
    problem.evaluate(guess, 0.0)  # loads the compiled kernels before the clock starts
    start = time.perf_counter()
    branch = continue_branch(problem, guess, 0.0, loading.theta_end, settings, progress, parameter_name="theta")
    p = len(branch)
    N = problem.N
    points = np.empty((p, N, 3))
    frames = np.empty((p, N, 3, 3))
    curvature = np.empty((p, N, 3))
    qnorm_err = np.empty(p)
    eigs = np.full((p, 3), np.nan)
    moments = np.empty((p, len(problem.loading_edges)))
    for i, (u, th) in enumerate(zip(branch.x, branch.lam)):
        X, F, kap, _, qn = problem.nodes_and_frames(u, th)
        points[i], frames[i], curvature[i] = X, F, kap
        qnorm_err[i] = float(np.max(np.abs(qn - 1.0)))
        moments[i] = problem.loading_moments(u, th)
        if options.stability:
            eigs[i] = lowest_eigenvalues(problem.evaluate(u, th).jac_x)
    wall = time.perf_counter() - start
    # output nodes ordered by arc length from the first loading point
    s = (problem.s_nodes - ring.loading_points[0].s) % ring.length
    order = np.argsort(s, kind="stable")
    s = s[order]
    return result_from_branch(
        branch, model=Model.DER, ring=ring, section=section, material=material, loading=loading, options=options,
        continuation=settings, stiffness=stiffness, wall_seconds=wall, node_s=s, points=points[:, order] * ring.R0,
        frames=frames[:, order], curvature_bar=curvature[:, order], frame_error=qnorm_err,
        lowest_eigenvalue=eigs[:, 0],
        model_data={"loading_moments": moments, "lowest_eigenvalues": eigs, "unknowns": branch.x,
                    "edge_lengths_bar": problem.ell, "nodes": N, "stretch_stiffness_bar": k_s},
    )
