"""Pseudo-arclength continuation of ``R(x, lam) = 0`` (physics-free).

Contract: given a problem that evaluates the residual ``R`` (``n`` values), its Jacobians
``dR/dx`` (``n x n``, a dense array or a scipy sparse matrix) and ``dR/dlam`` (``n``) and optionally a few scalar
*observables* with their gradients, follow the solution curve from a converged start
point until ``lam`` reaches ``lam_end``, with adaptive steps. Along the way record, per
accepted point: ``lam``, ``x``, the unit tangent, arclength, the observables and their
derivatives along the curve, the sign of ``det(dR/dx)`` and Newton statistics; and the
special points: turning points in ``lam`` (folds) and other sign changes of
``det(dR/dx)`` (branch points). A failing step never loses the converged part: the
result carries a :class:`Status` and a human-readable reason.

Method (Keller's pseudo-arclength continuation, e.g. Allgower & Georg, *Introduction
to Numerical Continuation Methods*, ch. 2): predictor ``(x, lam) + ds t`` along the
unit tangent ``t`` (null vector of ``[R_x R_lam]``, oriented by the previous one), Newton
corrector on the bordered system

    [ R_x   R_lam ] [dx  ]     [ R                                        ]
    [ t_x^T t_lam ] [dlam] = - [ t . ((x, lam) - (x, lam)_predicted)      ]

and step control from the Newton iteration count and the turning of the tangent.
Under parameter (``lam``) control the stability index changes exactly where
``det(R_x)`` changes sign, which is what :attr:`Branch.stability_parity` tracks.

The module knows nothing about rods; it is tested on toy problems with known folds.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple, Protocol

import sys

import numpy as np

from .interpolation import hermite, hermite_stationary_points

__all__ = [
    "Branch",
    "ContinuationProblem",
    "ContinuationSettings",
    "Evaluation",
    "SpecialPoint",
    "SpecialPointKind",
    "Status",
    "continue_branch",
    "correct",
    "newton",
    "tangent_and_det_sign",
]


class Evaluation(NamedTuple):
    """What a problem returns at ``(x, lam)``."""

    residual: np.ndarray          # (n,)
    jac_x: np.ndarray             # (n, n)
    jac_lam: np.ndarray           # (n,)
    observables: np.ndarray | None = None       # (k,)
    observables_x: np.ndarray | None = None     # (k, n) gradients
    observables_lam: np.ndarray | None = None   # (k,) partial derivatives in lam


class ContinuationProblem(Protocol):
    """The protocol the continuation engine sees.

    Optional methods the engine uses where a problem has them:

    - ``residual(x, lam)``: the residual alone (the chord corrector of dense problems);
    - ``admissible_fraction(x, lam, dx, dlam) -> float``: the largest fraction in (0, 1] of
      an update from ``(x, lam)`` the problem admits (a contact problem: the part that
      brings no strands through the barrier). The predictor step and every Newton update
      are scaled by it (by no less than :data:`SMALLEST_FRACTION`);
    - ``corner_explained(x0, lam0, x1, lam1) -> bool``: after a converged step whose tangent
      turned by more than twice ``max_tangent_angle``, whether the problem expects a corner
      between the two points (a contact model: a pair of strands entered the barrier
      there; the hard contact's path has a corner that the barrier rounds over a tiny arc
      length, which halving the step would resolve at the cost of a converged corrector
      per halving). The step is then accepted;
    - ``restart_requested() -> bool``: after a failed step, whether the problem asks the
      run to end at once (status ``STEP_TOO_SMALL``) so that its caller can change the
      problem (renumber its unknowns) and restart, instead of halving the step further.
    """

    def evaluate(self, x: np.ndarray, lam: float) -> Evaluation: ...


class Status(enum.Enum):
    """Outcome of a continuation run."""

    COMPLETED = "completed"
    STEP_TOO_SMALL = "step_too_small"
    MAX_STEPS = "max_steps"
    START_FAILED = "start_failed"
    TURNED_BACK = "turned_back"

    @property
    def ok(self) -> bool:
        return self is Status.COMPLETED


class SpecialPointKind(enum.Enum):
    TURNING_POINT = "turning_point"  # fold in lam: d lam / ds changes sign
    BRANCH_POINT = "branch_point"    # det(R_x) changes sign without a fold


@dataclass(frozen=True)
class SpecialPoint:
    """A special point located between accepted points ``index`` and ``index + 1``.

    ``lam`` and ``s`` are estimates (cubic Hermite interpolation for turning points,
    linear interpolation in ``s`` of the bracket otherwise).
    """

    kind: SpecialPointKind
    index: int
    s: float
    lam: float


#: A step below this fraction of the largest step taken regrows with
#: ``ContinuationSettings.step_regrowth``.
REGROWTH_BELOW = 0.1

_CORRECTORS = ("auto", "newton", "chord")
_PREDICTORS = ("auto", "tangent", "quadratic")


@dataclass(frozen=True)
class ContinuationSettings:
    """Step control of :func:`continue_branch` (all lengths in the ``(x, lam)`` metric).

    Parameters
    ----------
    initial_step, min_step, max_step
        Arclength step bounds.
    max_lam_step
        Largest predicted change of ``lam`` per step (resolution of the recorded curves);
        steps whose corrector moves ``lam`` by more than 1.2 times this are retried
        smaller.
    max_tangent_angle
        Largest angle (rad) between successive tangents; bigger turns shrink the step.
    tolerance
        Newton stops when ``max |R| <= tolerance`` ...
    step_tolerance
        ... or when a Newton update is below this in max norm (quadratic convergence
        makes the solution accurate far beyond it; this also stops iterating on the
        round-off floor of badly scaled residuals).
    max_iterations
        Newton iterations per corrector before the step is retried smaller.
    target_iterations
        Steps grow when the corrector needs fewer iterations, shrink when more.
    step_regrowth
        ... by the factor ``(target_iterations / iterations) ** 0.5`` (between 0.5 and 2
        per step, and no more than the tangent's turning allows), with this exponent
        instead of 0.5 while the step is below :data:`REGROWTH_BELOW` times the largest
        step taken (after cuts). The default 0.5 changes nothing; 1 regrows the steps
        faster, for a stiff problem whose Newton needs about the same few iterations from
        any predictor however close (the full ring's).
    regrowth_limit
        Above 2 (the default, which changes nothing): while the step is below
        :data:`REGROWTH_BELOW` times the largest one and Newton needed fewer iterations
        than its target, the step is scaled by ``max_tangent_angle / angle`` (the turn of
        the tangent over it; at least 1/2, at most this limit) instead. Round a sharp
        corner of the path (where a contact sets in) the steps are cut to its radius; its
        Newton effort says nothing about how fast they may grow past it, the tangent does.
    reference_step
        The largest step taken before this run (0: none), for the rule above: a path
        followed in pieces (the full ring's with contact) carries it on at a restart.
    max_steps
        Hard limit on accepted steps.
    corrector
        ``"newton"``: full Newton, the Jacobian evaluated and factorised at every iterate
        (the original algorithm). ``"chord"``: chord Newton on the factorisation of the
        bordered Jacobian of the last accepted point (the one the tangent is computed
        with), the residual alone evaluated per iterate and the Jacobian once per accepted
        point; full Newton takes over from the predicted point when the chord iteration
        does not contract by half per iterate. It needs a problem with a
        ``residual(x, lam)`` method and a dense Jacobian, otherwise it is Newton.
        ``"auto"`` (default): ``"chord"`` where it applies.
    predictor
        ``"tangent"``: ``(x, lam) + ds t`` (the original algorithm). ``"quadratic"``: plus
        ``ds^2 / 2`` times the curvature of the path estimated from the last two tangents
        (``(t_k - t_{k-1}) / h``). ``"auto"`` (default): ``"quadratic"`` where the chord
        corrector is used, else ``"tangent"``.
    max_chord_iterations
        Chord iterations before full Newton takes over.

    With the defaults, problems without ``residual`` or with sparse Jacobians run exactly
    the original algorithm; ``corrector="newton", predictor="tangent"`` runs it for all.
    The step control is the same for both correctors except that the chord's iteration
    count is compared with twice ``target_iterations`` (it converges linearly).
    """

    initial_step: float = 0.05
    min_step: float = 1e-7
    max_step: float = 0.5
    max_lam_step: float = 0.05
    max_tangent_angle: float = 0.15
    tolerance: float = 1e-10
    step_tolerance: float = 1e-11
    max_iterations: int = 8
    target_iterations: int = 4
    max_steps: int = 5000
    corrector: str = "auto"
    predictor: str = "auto"
    max_chord_iterations: int = 10
    step_regrowth: float = 0.5
    regrowth_limit: float = 2.0
    reference_step: float = 0.0

    def __post_init__(self) -> None:
        if self.corrector not in _CORRECTORS:
            raise ValueError(f"ContinuationSettings.corrector must be one of {_CORRECTORS}, got {self.corrector!r}")
        if self.predictor not in _PREDICTORS:
            raise ValueError(f"ContinuationSettings.predictor must be one of {_PREDICTORS}, got {self.predictor!r}")
        if int(self.max_chord_iterations) < 1:
            raise ValueError(f"ContinuationSettings.max_chord_iterations must be >= 1, got "
                             f"{self.max_chord_iterations!r}")
        for name in ("initial_step", "min_step", "max_step", "max_lam_step", "max_tangent_angle", "tolerance",
                     "step_tolerance", "step_regrowth", "regrowth_limit"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"ContinuationSettings.{name} must be positive, got {value!r}")
        if not (math.isfinite(self.reference_step) and self.reference_step >= 0):
            raise ValueError(f"ContinuationSettings.reference_step must be >= 0, got {self.reference_step!r}")
        if self.min_step > self.max_step:
            raise ValueError(f"min_step {self.min_step} exceeds max_step {self.max_step}")
        for name in ("max_iterations", "target_iterations", "max_steps"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"ContinuationSettings.{name} must be >= 1, got {getattr(self, name)!r}")


@dataclass(frozen=True)
class Branch:
    """A followed solution curve, stored as columns over the accepted points.

    Attributes
    ----------
    lam, s : (p,) ndarray
        Parameter and arclength.
    x : (p, n) ndarray
        Solutions.
    tangent_x, tangent_lam : (p, n), (p,) ndarray
        Unit tangent (oriented along the direction of travel).
    observables, observables_ds : (p, k) ndarray
        Observables and their derivatives with respect to ``s`` (``k = 0`` if none).
    det_sign : (p,) ndarray of int
        Sign of ``det(R_x)``.
    stability_parity : (p,) ndarray of int
        Number of sign changes of ``det(R_x)`` since the start, modulo 2 (0 where the
        stability index equals that of the start point).
    iterations, residual_norm : (p,) ndarray
        Newton iterations of the corrector and final ``max |R|``.
    special_points : list of SpecialPoint
    status : Status
    message : str
        Why the run ended.
    evaluations, residual_evaluations : int
        Calls of the problem's ``evaluate`` (residual and Jacobians) and of its
        ``residual`` alone (chord corrector).
    """

    lam: np.ndarray
    s: np.ndarray
    x: np.ndarray
    tangent_x: np.ndarray
    tangent_lam: np.ndarray
    observables: np.ndarray
    observables_ds: np.ndarray
    det_sign: np.ndarray
    stability_parity: np.ndarray
    iterations: np.ndarray
    residual_norm: np.ndarray
    special_points: list[SpecialPoint] = field(default_factory=list)
    status: Status = Status.COMPLETED
    message: str = ""
    evaluations: int = 0
    residual_evaluations: int = 0

    def __len__(self) -> int:
        return len(self.lam)

    def dlam_ds(self) -> np.ndarray:
        return self.tangent_lam


class _NewtonOutcome(NamedTuple):
    x: np.ndarray
    lam: float
    evaluation: Evaluation | None
    iterations: int
    residual_norm: float
    converged: bool
    reason: str


def _is_sparse(J) -> bool:
    # scipy.sparse is imported lazily: without it no matrix can be sparse
    sparse = sys.modules.get("scipy.sparse")
    return sparse is not None and sparse.issparse(J)


class _SparseLU:
    """LU of a sparse matrix with its determinant sign.

    A matrix that is banded, as numbered or in the renumbering its ``band_order``
    attribute gives (position -> unknown; a problem whose unknowns go round a ring sets
    it to :func:`ringfold.banded.folded_order`), is factored by LAPACK's banded LU with
    partial pivoting (:class:`ringfold.banded.BandedLU`); a ``band_width`` attribute
    ``(kl, ku)`` saves measuring the band (it must be that of the renumbered pattern), and
    ``band_symmetric = True`` (the problem's promise that the matrix is symmetric, as a
    Hessian is) lets a banded Cholesky factorization serve wherever the matrix is
    positive definite (its determinant is then positive). Otherwise SuperLU with the
    natural column order (the problems here order unknowns along the ring, which makes
    their Jacobians banded) and a relaxed pivoting threshold that prefers the diagonal, as
    suits the nearly symmetric Jacobians of energies.
    """

    def __init__(self, J):
        from .banded import BandedLU

        order, width = getattr(J, "band_order", None), getattr(J, "band_width", None)
        symmetric = bool(getattr(J, "band_symmetric", False))
        J = J.tocsc()
        self.banded = BandedLU.factor(J, order, width=width, symmetric=symmetric)
        if self.banded is None:
            import scipy.sparse.linalg

            self.lu = scipy.sparse.linalg.splu(J, permc_spec="NATURAL", diag_pivot_thresh=0.1)

    def solve(self, b: np.ndarray) -> np.ndarray:
        return self.banded.solve(b) if self.banded is not None else self.lu.solve(b)

    @property
    def det_sign(self) -> int:
        if self.banded is not None:
            return self.banded.det_sign
        d = self.lu.U.diagonal()
        from .dense import _permutation_parity

        return int(np.prod(np.sign(d))) * _permutation_parity(self.lu.perm_r) * _permutation_parity(self.lu.perm_c)


def _bordered(J, jl: np.ndarray, bx: np.ndarray, bl: float) -> np.ndarray:
    """``[[J, jl], [bx^T, bl]]`` as a dense array."""
    n = J.shape[0]
    A = np.empty((n + 1, n + 1))
    A[:n, :n] = J
    A[:n, n] = jl
    A[n, :n] = bx
    A[n, n] = bl
    return A


def _solve_bordered(J, jl, bx, bl, f, g, lu=None):
    """Solve ``[[J, jl], [bx^T, bl]] [y; mu] = [f; g]``.

    Dense ``J``: directly. Sparse ``J``: block elimination with one LU of ``J`` (``lu``
    if given), falling back to the sparse bordered matrix when the Schur complement is
    too small (``J`` singular to working precision, as exactly at a fold).
    """
    if not _is_sparse(J):
        n = J.shape[0]
        rhs = np.empty(n + 1)
        rhs[:n] = f
        rhs[n] = g
        d = np.linalg.solve(_bordered(J, jl, bx, bl), rhs)
        return d[:n], float(d[n])
    lu = lu or _SparseLU(J)
    z = lu.solve(np.column_stack([f, jl]))  # both right-hand sides in one sweep
    z1, z2 = z[:, 0], z[:, 1]
    schur = bl - float(bx @ z2)
    scale = abs(bl) + float(np.linalg.norm(bx) * np.linalg.norm(z2))
    if np.all(np.isfinite(z2)) and abs(schur) > 1e-10 * scale:
        mu = (g - float(bx @ z1)) / schur
        return z1 - mu * z2, mu
    import scipy.sparse
    import scipy.sparse.linalg

    B = scipy.sparse.bmat([[J, scipy.sparse.csc_matrix(jl[:, None])],
                           [scipy.sparse.csc_matrix(bx[None, :]), np.array([[bl]])]], format="csc")
    rhs = np.append(f, g)
    d = scipy.sparse.linalg.splu(B).solve(rhs)
    return d[:-1], float(d[-1])


def det_sign(J) -> int:
    """Sign of ``det(J)`` for a dense or sparse square matrix (0 if singular)."""
    if _is_sparse(J):
        try:
            return _SparseLU(J).det_sign
        except RuntimeError:  # exactly singular
            return 0
    sign, _ = np.linalg.slogdet(J)
    return int(np.sign(sign))


# --- dense Jacobians: small bordered systems in compiled code (ringfold.dense) ----------
class _DenseBorderedLU(NamedTuple):
    """A factorised bordered matrix ``B = [[J, jl], [bx^T, bl]]`` and its null-vector solve."""

    lu: np.ndarray
    piv: np.ndarray
    bx: np.ndarray
    bl: float


def _dense_tangent(ev: Evaluation, previous: tuple[np.ndarray, float] | None):
    """:func:`_tangent_and_det_sign` for a dense ``R_x`` with one compiled LU of the bordered matrix.

    ``v = B^{-1} e_{n+1}`` for ``B = [[R_x, R_lam], [b^T]]`` is the (unnormalised) tangent and,
    since ``B [[I, v_x], [0, v_lam]] = [[R_x, 0], [b_x^T, 1]]``, ``det(R_x) = det(B) v_lam``:
    the same factorisation gives the sign of ``det(R_x)``. Returns ``None`` when ``B`` is
    singular (the caller falls back to the general path), else ``(tangent, sign, lu)``.
    """
    from .dense import _bordered_lu, _lu_solve

    n = ev.jac_x.shape[0]
    if previous is None:
        bx, bl = np.zeros(n), 1.0
    else:
        bx, bl = previous
    LU, piv, sign_b = _bordered_lu(ev.jac_x, ev.jac_lam, bx, float(bl))
    if sign_b == 0:
        return None
    e = np.zeros(n + 1)
    e[n] = 1.0
    v = _lu_solve(LU, piv, e)
    if not np.all(np.isfinite(v)):
        return None
    vl = float(v[n])
    sign = int(sign_b * (1 if vl > 0.0 else (-1 if vl < 0.0 else 0)))
    norm = math.sqrt(float(v @ v))
    t = v / norm
    tx, tl = t[:n], float(t[n])
    if previous is None and tl < 0.0:
        tx, tl = -tx, -tl
    return (tx, tl), sign, _DenseBorderedLU(LU, piv, np.asarray(bx, dtype=float), float(bl))


def load_kernels(evaluation: Evaluation, x: np.ndarray, lam: float = 0.0, problem=None) -> None:
    """Run the engine's compiled kernels once on a problem's evaluation at ``(x, lam)`` (dense:
    tangent, LU, chord update, and ``problem.chord_correct`` if it has one; sparse: the
    factorisation and its determinant sign), so that numba loads (or, on a first run,
    compiles) them before a caller's clock starts; nothing is kept."""
    from .dense import _permutation_parity, chord_update

    if _is_sparse(evaluation.jac_x):
        from .banded import load_kernels as load_banded

        load_banded()
        _permutation_parity(np.arange(3, dtype=np.int32))  # SuperLU's determinant sign (int32 permutations)
        lu = _SparseLU(evaluation.jac_x)
        lu.solve(np.asarray(evaluation.residual, dtype=float))
        lu.det_sign  # noqa: B018  (its parity kernel)
        return
    got = _dense_tangent(evaluation, None)
    if got is None:
        return
    (tx, tl), _, lu = got
    x = np.ascontiguousarray(x, dtype=float)
    n = x.shape[0]
    t = np.append(tx, tl)
    u = t.copy()
    u[:n] -= lu.bx
    u[n] -= lu.bl
    chord_update(lu.lu, lu.piv, t, u, x, float(lam), x, float(lam), np.ascontiguousarray(evaluation.residual),
                 np.empty(n + 1))
    if callable(getattr(problem, "chord_correct", None)):
        problem.chord_correct(x, float(lam), t, u, lu.lu, lu.piv, 1e-10, 1, 0.0)


def _chord_correct(problem, xp: np.ndarray, lp: float, tangent: tuple[np.ndarray, float], lu: _DenseBorderedLU,
                   tolerance: float, max_iterations: int, step_tolerance: float, counters: list[int]):
    """Chord Newton for the corrector from the predicted point ``(xp, lp)``.

    The iteration matrix is the factorised bordered Jacobian ``B = [[R_x, R_lam], [b^T]]`` of
    the last accepted point, whose border ``b`` is the tangent before it; the corrector's
    last row is the current tangent ``t`` instead, which a Sherman-Morrison correction
    accounts for exactly: with ``v = B^{-1} e_{n+1}`` parallel to ``t``,
    ``(B + e_{n+1} (t - b)^T)^{-1} r = y - t ((t - b) . y)`` where ``y = B^{-1} r``.
    Each iterate costs one ``problem.residual`` and two triangular solves; at convergence the
    problem is evaluated once (Jacobians for the tangent and the observables). The stopping
    rules are Newton's (``max |R| <= tolerance`` or an update below ``step_tolerance``).
    Returns ``None`` when the iteration does not contract by half per iterate (or is not
    finite) within ``max_iterations``: the caller then runs full Newton.

    A problem that offers ``chord_correct(xp, lp, t, u, LU, piv, tolerance, max_iterations,
    step_tolerance) -> (converged, x, lam, iterations, residual_calls)`` runs this loop in its
    own compiled code (the same arithmetic with :func:`ringfold.dense.chord_update`, so the same iterates
    bit for bit); otherwise it runs here, one ``problem.residual`` call per iterate.
    """
    tx, tl = tangent
    n = xp.shape[0]
    t = np.empty(n + 1)
    t[:n] = tx
    t[n] = tl
    u = t.copy()
    u[:n] -= lu.bx
    u[n] -= lu.bl
    compiled = getattr(problem, "chord_correct", None)
    if callable(compiled):
        converged, x, lam, its, calls = compiled(xp, lp, t, u, lu.lu, lu.piv, tolerance, max_iterations,
                                                 step_tolerance)
        counters[1] += calls
        if not converged:
            return None
    else:
        got = _chord_iterate(problem, xp, lp, t, u, lu, tolerance, max_iterations, step_tolerance, counters)
        if got is None:
            return None
        x, lam, its = got
    ev = problem.evaluate(x, lam)
    counters[0] += 1
    g = float(tx @ (x - xp)) + tl * (lam - lp)
    rn = max(float(np.max(np.abs(ev.residual))) if n else 0.0, abs(g))
    if not math.isfinite(rn):
        return None
    return _NewtonOutcome(x, lam, ev, its, rn, True, "")


def _chord_iterate(problem, xp, lp, t, u, lu: _DenseBorderedLU, tolerance, max_iterations, step_tolerance,
                   counters):
    """The chord iterates of :func:`_chord_correct` in Python: ``(x, lam, iterations)`` or ``None``."""
    from .dense import chord_update

    n = xp.shape[0]
    x = xp.copy()
    lam = lp
    step = np.empty(n + 1)
    previous = math.inf
    for it in range(max_iterations + 1):
        r = problem.residual(x, lam)
        counters[1] += 1
        rn, dmax = chord_update(lu.lu, lu.piv, t, u, x, lam, xp, lp, r, step)
        if not math.isfinite(rn):
            return None
        if rn <= tolerance:
            return x, lam, it
        if it == max_iterations or (it >= 1 and rn > 0.5 * previous) or not math.isfinite(dmax):
            return None
        previous = rn
        x = x + step[:n]
        lam = lam + float(step[n])
        if it >= 1 and dmax <= step_tolerance:
            return x, lam, it + 1
    return None


def newton(problem: ContinuationProblem, x: np.ndarray, lam: float, *, tolerance: float = 1e-10,
           step_tolerance: float = 1e-11, max_iterations: int = 20, patient: bool = False) -> _NewtonOutcome:
    """Newton's method on ``R(x, lam) = 0`` at fixed ``lam`` (``patient``: see the corrector)."""
    return _correct(problem, x, lam, None, tolerance, max_iterations, step_tolerance=step_tolerance, patient=patient)


def correct(problem: ContinuationProblem, x: np.ndarray, lam: float,
            tangent: tuple[np.ndarray, float] | None = None,
            settings: ContinuationSettings = ContinuationSettings(), *, tolerance: float | None = None,
            step_tolerance: float | None = None, max_iterations: int | None = None,
            counter: list[int] | None = None) -> _NewtonOutcome:
    """The engine's Newton corrector, for callers that step along a curve themselves.

    With ``tangent = None``: Newton on ``R(x, lam) = 0`` at fixed ``lam``. With
    ``tangent = (t_x, t_lam)``: Newton on ``R = 0`` together with the pseudo-arclength
    equation ``t . ((x, lam) - (x0, lam0)) = 0``, i.e. on the hyperplane through the given
    point ``(x0, lam0)`` orthogonal to ``t`` (the corrector :func:`continue_branch` applies
    after each predictor). Tolerances default to ``settings``'; ``counter`` (a one-element
    list) is incremented once per evaluation of the problem.
    """
    x = np.asarray(x, dtype=float)
    border = None if tangent is None else (np.asarray(tangent[0], dtype=float), float(tangent[1]), x, float(lam))
    return _correct(problem, x, float(lam), border,
                    settings.tolerance if tolerance is None else tolerance,
                    settings.max_iterations if max_iterations is None else max_iterations, counter,
                    settings.step_tolerance if step_tolerance is None else step_tolerance)


def tangent_and_det_sign(evaluation: Evaluation, previous: tuple[np.ndarray, float] | None = None):
    """Unit tangent ``(t_x, t_lam)`` of the curve and the sign of ``det(R_x)`` at an evaluated point.

    The tangent is oriented like ``previous`` (``t . previous > 0``), else with
    ``t_lam > 0``; it solves the bordered system ``[R_x R_lam; previous^T] t = (0, 1)``,
    which stays regular at simple folds (the same computation :func:`continue_branch`
    records at every accepted point).
    """
    return _tangent_and_det_sign(evaluation, previous)


#: Newton updates below this (relative to the unknowns' size) that no longer contract
#: mean the iteration has reached the accuracy floor of an ill-conditioned Jacobian.
_STAGNATION = 1e-5

#: Smallest fraction of a predictor or Newton update a problem's ``admissible_fraction`` may impose.
SMALLEST_FRACTION = 1.0 / 64.0


def _correct(problem, x, lam, border, tolerance, max_iterations, counter=None, step_tolerance=0.0,
             patient: bool = False) -> _NewtonOutcome:
    """Newton corrector; ``border = (t_x, t_lam, x_p, lam_p)`` adds the arclength equation.

    A residual that more than doubles after the second iterate means divergence; ``patient``
    waits until it also exceeds the first residual (stiff problems, whose max-norm residual
    can jump while Newton's updates still shrink, as the full ring's at fixed parameter).
    """
    x = np.array(x, dtype=float)
    admissible = getattr(problem, "admissible_fraction", None)
    previous = math.inf
    first = math.inf
    last_step = math.inf
    step_before = math.inf
    for it in range(max_iterations + 1):
        ev = problem.evaluate(x, lam)
        if counter is not None:
            counter[0] += 1
        r = ev.residual
        rn = float(np.max(np.abs(r))) if r.size else 0.0
        if border is not None:
            tx, tl, xp, lp = border
            g = float(tx @ (x - xp) + tl * (lam - lp))
            rn_all = max(rn, abs(g))
        else:
            rn_all = rn
        if not math.isfinite(rn_all):
            return _NewtonOutcome(x, lam, None, it, rn_all, False, "residual is not finite")
        if rn_all <= tolerance:
            return _NewtonOutcome(x, lam, ev, it, rn_all, True, "")
        if it == max_iterations:
            return _NewtonOutcome(x, lam, ev, it, rn_all, False,
                                  f"no convergence in {max_iterations} Newton iterations (max |R| = {rn_all:.2e})")
        if it == 0:
            first = rn_all
        if it >= 2 and rn_all > 2.0 * previous and rn_all > 1e3 * tolerance and not (patient and rn_all < first):
            if last_step <= 1e3 * step_tolerance:
                # the residual only fluctuates on its round-off floor after tiny updates
                return _NewtonOutcome(x, lam, ev, it, rn_all, True, "")
            return _NewtonOutcome(x, lam, ev, it, rn_all, False, f"Newton diverging (max |R| = {rn_all:.2e})")
        previous = rn_all
        try:
            if border is None:
                d = _SparseLU(ev.jac_x).solve(-r) if _is_sparse(ev.jac_x) else np.linalg.solve(ev.jac_x, -r)
                if admissible is not None:
                    d = d * max(admissible(x, lam, d, 0.0), SMALLEST_FRACTION)
                x = x + d
            else:
                dx, dl = _solve_bordered(ev.jac_x, ev.jac_lam, tx, tl, -r, -g)
                if admissible is not None:
                    a = max(admissible(x, lam, dx, dl), SMALLEST_FRACTION)
                    dx, dl = a * dx, a * dl
                d = np.append(dx, dl)
                x = x + dx
                lam = lam + dl
            if not np.all(np.isfinite(x)):
                raise ValueError("non-finite Newton update")
            step_before, last_step = last_step, float(np.max(np.abs(d)))
            if it >= 1 and last_step <= step_tolerance:
                # converged to round-off; the Jacobian of the previous iterate is kept
                return _NewtonOutcome(x, lam, ev, it + 1, rn_all, True, "")
            if it >= 2 and last_step <= _STAGNATION * (1.0 + float(np.max(np.abs(x)))) and last_step > 0.5 * step_before:
                # updates stopped contracting at the accuracy floor of an ill-conditioned
                # Jacobian (cond * eps): the iterate is as good as this arithmetic allows
                return _NewtonOutcome(x, lam, ev, it + 1, rn_all, True, "")
        except (np.linalg.LinAlgError, ValueError, RuntimeError) as exc:
            return _NewtonOutcome(x, lam, ev, it, rn_all, False, f"singular Newton system ({exc})")
    raise AssertionError("unreachable")  # pragma: no cover


def _tangent_and_det_sign(ev: Evaluation, previous: tuple[np.ndarray, float] | None):
    """Unit null vector of ``[R_x R_lam]`` (oriented like ``previous``, else ``dlam > 0``)
    and the sign of ``det(R_x)``.

    The tangent solves the bordered system ``[R_x R_lam; b^T] t = (0, 1)`` with ``b`` the
    previous tangent (or ``e_lam`` at the start), which stays regular at simple folds.
    """
    n = ev.jac_x.shape[0]
    if previous is None:
        bx, bl = np.zeros(n), 1.0
    else:
        bx, bl = previous
    lu = None
    if _is_sparse(ev.jac_x):
        try:
            lu = _SparseLU(ev.jac_x)
            sign = lu.det_sign
        except RuntimeError:
            lu, sign = None, 0
    else:
        sign = det_sign(ev.jac_x)
    if lu is None and _is_sparse(ev.jac_x):
        import scipy.sparse
        import scipy.sparse.linalg

        B = scipy.sparse.bmat([[ev.jac_x, scipy.sparse.csc_matrix(ev.jac_lam[:, None])],
                               [scipy.sparse.csc_matrix(bx[None, :]), np.array([[bl]])]], format="csc")
        t = scipy.sparse.linalg.splu(B).solve(np.append(np.zeros(n), 1.0))
        tx, tl = t[:-1], float(t[-1])
    else:
        tx, tl = _solve_bordered(ev.jac_x, ev.jac_lam, bx, bl, np.zeros(n), 1.0, lu)
    norm = math.sqrt(float(tx @ tx) + tl * tl)
    tx, tl = tx / norm, tl / norm
    if previous is None and tl < 0.0:
        tx, tl = -tx, -tl
    return (tx, tl), sign


def _land_in_substeps(problem: ContinuationProblem, x: np.ndarray, lam: float, lam_end: float, tangent,
                      settings: ContinuationSettings, counter) -> _NewtonOutcome | None:
    """Reach ``lam_end`` from the accepted point ``(x, lam)`` by Newton at fixed parameter in
    substeps (4, then 16), each started from the tangent's prediction: where Newton's basin
    at fixed parameter is narrow (a soft mode), a short stride lands in it. ``None`` if not."""
    dx_dlam = np.asarray(tangent[0]) / float(tangent[1])
    for pieces in (4, 16):
        xk, lk, out = x, lam, None
        for k in range(1, pieces + 1):
            target = lam + (lam_end - lam) * k / pieces
            out = _correct(problem, xk + (target - lk) * dx_dlam, target, None, settings.tolerance,
                           2 * settings.max_iterations, counter, settings.step_tolerance, patient=True)
            if not out.converged:
                break
            xk, lk = out.x, target
        if out is not None and out.converged:
            return out
    return None


def continue_branch(problem: ContinuationProblem, x0: np.ndarray, lam0: float, lam_end: float,
                    settings: ContinuationSettings = ContinuationSettings(),
                    progress: Callable[[float], None] | None = None, parameter_name: str = "lam") -> Branch:
    """Follow the solution curve through ``(x0, lam0)`` until ``lam = lam_end``.

    Parameters
    ----------
    problem
        Implements :class:`ContinuationProblem`.
    x0, lam0
        Start guess (corrected by Newton at fixed ``lam0`` first).
    lam_end
        End parameter; the run moves towards it and the last point sits exactly on it.
    settings
        Step control.
    progress
        Called with the fraction ``(lam - lam0) / (lam_end - lam0)`` of the furthest point.
    parameter_name
        How messages name the parameter.

    Returns
    -------
    Branch
        Everything that converged, with a status and reason.
    """
    direction = 1.0 if lam_end >= lam0 else -1.0
    counter = [0, 0]  # evaluate calls, residual calls
    cols: dict[str, list] = {k: [] for k in ("lam", "s", "x", "tx", "tl", "obs", "obs_ds", "det", "it", "res")}
    special: list[SpecialPoint] = []

    def finish(status: Status, message: str) -> Branch:
        p = len(cols["lam"])
        n = len(x0)
        k = len(cols["obs"][0]) if p and cols["obs"][0] is not None else 0
        det = np.array(cols["det"], dtype=int)
        parity = np.concatenate([[0], np.cumsum(det[1:] != det[:-1])]) % 2 if p else np.zeros(0, int)
        return Branch(
            lam=np.array(cols["lam"]), s=np.array(cols["s"]),
            x=np.array(cols["x"]).reshape(p, n),
            tangent_x=np.array(cols["tx"]).reshape(p, n), tangent_lam=np.array(cols["tl"]),
            observables=np.array(cols["obs"]).reshape(p, k) if k else np.zeros((p, 0)),
            observables_ds=np.array(cols["obs_ds"]).reshape(p, k) if k else np.zeros((p, 0)),
            det_sign=det, stability_parity=parity.astype(int),
            iterations=np.array(cols["it"], dtype=int), residual_norm=np.array(cols["res"]),
            special_points=special, status=status, message=message, evaluations=counter[0],
            residual_evaluations=counter[1],
        )

    def record(out: _NewtonOutcome, s: float, tangent: tuple[np.ndarray, float], det_sign: int):
        ev = out.evaluation
        tx, tl = tangent
        cols["lam"].append(out.lam)
        cols["s"].append(s)
        cols["x"].append(out.x.copy())
        cols["tx"].append(tx)
        cols["tl"].append(tl)
        if ev.observables is not None:
            ds = ev.observables_x @ tx
            if ev.observables_lam is not None:
                ds = ds + ev.observables_lam * tl
            cols["obs"].append(np.asarray(ev.observables, float).copy())
            cols["obs_ds"].append(ds)
        else:
            cols["obs"].append(None)
            cols["obs_ds"].append(None)
        cols["det"].append(det_sign)
        cols["it"].append(out.iterations)
        cols["res"].append(out.residual_norm)
        if progress is not None and lam_end != lam0:
            progress(min(1.0, max(0.0, (out.lam - lam0) / (lam_end - lam0))))

    start = _correct(problem, x0, lam0, None, settings.tolerance, 2 * settings.max_iterations, counter,
                     settings.step_tolerance)
    if not start.converged:
        return finish(Status.START_FAILED, f"start point at {parameter_name} = {lam0} did not converge: {start.reason}")
    # chord corrector and quadratic predictor where they apply (see ContinuationSettings)
    chord = (settings.corrector != "newton" and callable(getattr(problem, "residual", None))
             and not _is_sparse(start.evaluation.jac_x))
    quadratic = settings.predictor == "quadratic" or (settings.predictor == "auto" and chord)

    def tangent_at(ev: Evaluation, previous):
        """Tangent, det sign and (chord only) the factorised bordered Jacobian it came from."""
        if chord:
            got = _dense_tangent(ev, previous)
            if got is not None:
                return got
        t, sign = _tangent_and_det_sign(ev, previous)
        return t, sign, None

    admissible = getattr(problem, "admissible_fraction", None)
    restart = getattr(problem, "restart_requested", None)
    corner = getattr(problem, "corner_explained", None)
    tangent, det, lu = tangent_at(start.evaluation, None)
    if direction < 0:
        tangent = (-tangent[0], -tangent[1])
    record(start, 0.0, tangent, det)
    x, lam, s = start.x, start.lam, 0.0
    ds = settings.initial_step
    last_tangent, last_ds = None, 0.0  # the tangent before the current one and the step between them
    largest = max(settings.initial_step, settings.reference_step)  # the largest step so far (see step_regrowth)

    for _ in range(settings.max_steps):
        tx, tl = tangent
        # keep |dlam| per step bounded so curves are resolved
        if abs(tl) > 0:
            ds = min(ds, settings.max_lam_step / abs(tl))
        ds = min(ds, settings.max_step)
        while True:
            if admissible is not None:  # the problem may admit only part of the step (contact)
                ds *= max(admissible(x, lam, ds * tx, ds * tl), SMALLEST_FRACTION)
            xp, lp = x + ds * tx, lam + ds * tl
            step = ds  # the step along the tangent: t . (new point - last point)
            if quadratic and last_tangent is not None:
                # second-order term of the path, its curvature from the last two tangents
                c = 0.5 * ds * ds / last_ds
                xp = xp + c * (tx - last_tangent[0])
                lp = lp + c * (tl - last_tangent[1])
                # the corrector's hyperplane moved along t by c (1 - t . t_prev): keep s the
                # projected distance, as with the tangent predictor
                step = ds + c * (1.0 - float(tx @ last_tangent[0]) - tl * last_tangent[1])
            out = None
            if lu is not None:
                out = _chord_correct(problem, xp, lp, tangent, lu, settings.tolerance, settings.max_chord_iterations,
                                     settings.step_tolerance, counter)
            used_chord = out is not None
            if out is None:
                out = _correct(problem, xp, lp, (tx, tl, xp, lp), settings.tolerance, settings.max_iterations,
                               counter, settings.step_tolerance)
            reason = out.reason
            if out.converged:
                new_tangent, new_det, new_lu = tangent_at(out.evaluation, tangent)
                angle = math.acos(min(1.0, max(-1.0, float(new_tangent[0] @ tx + new_tangent[1] * tl))))
                if abs(out.lam - lam) > 1.2 * settings.max_lam_step:
                    reason = f"the corrector moved {parameter_name} by {abs(out.lam - lam):.3g}"
                elif angle <= 2.0 * settings.max_tangent_angle:
                    break
                elif corner is not None and corner(x, lam, out.x, out.lam):
                    break
                else:
                    reason = f"tangent turned by {angle:.3f} rad"
            ds *= 0.5
            if restart is not None and restart():
                return finish(Status.STEP_TOO_SMALL,
                              f"the problem asked to restart near {parameter_name} = {lam:.6g} (s = {s:.6g}); "
                              f"last failure: {reason}")
            if ds < settings.min_step:
                return finish(Status.STEP_TOO_SMALL,
                              f"step size fell below {settings.min_step:g} near {parameter_name} = {lam:.6g} "
                              f"(s = {s:.6g}); last failure: {reason}")
        # reached the end parameter? land exactly on it at fixed lam
        if (out.lam - lam_end) * direction >= 0.0:
            f = (lam_end - lam) / (out.lam - lam)
            guess = x + f * (out.x - x)
            end = _correct(problem, guess, lam_end, None, settings.tolerance, 2 * settings.max_iterations, counter,
                           settings.step_tolerance, patient=True)
            if not end.converged:  # retry from the last accepted point itself
                end = _correct(problem, x, lam_end, None, settings.tolerance, 2 * settings.max_iterations, counter,
                               settings.step_tolerance, patient=True)
            if not end.converged and abs(tangent[1]) > 0.0:
                end = _land_in_substeps(problem, x, lam, lam_end, tangent, settings, counter) or end
            if not end.converged:
                return finish(Status.STEP_TOO_SMALL, f"final solve at {parameter_name} = {lam_end} failed: {end.reason}")
            end_tangent, end_det, _ = tangent_at(end.evaluation, tangent)
            s_end = s + f * step
            _detect(cols, special, end_tangent, end_det, s_end, end.lam)
            record(end, s_end, end_tangent, end_det)
            return finish(Status.COMPLETED, f"reached {parameter_name} = {lam_end:.6g}")
        if (out.lam - lam0) * direction < 0.0:
            _detect(cols, special, new_tangent, new_det, s + step, out.lam)
            record(out, s + step, new_tangent, new_det)
            return finish(Status.TURNED_BACK, f"the branch turned back past the start {parameter_name} = {lam0}")
        _detect(cols, special, new_tangent, new_det, s + step, out.lam)
        s += step
        record(out, s, new_tangent, new_det)
        last_tangent, last_ds = tangent, step
        x, lam, tangent, lu = out.x, out.lam, new_tangent, new_lu
        # step control: Newton effort (the chord converges linearly: twice the target) and tangent turning
        target = settings.target_iterations * (2 if used_chord else 1)
        largest = max(largest, step)
        exponent = settings.step_regrowth if ds < REGROWTH_BELOW * largest else 0.5
        factor = (target / max(out.iterations, 1)) ** exponent
        growth = 2.0
        if ds < REGROWTH_BELOW * largest and out.iterations < target and settings.regrowth_limit > 2.0:
            # regrowing after cuts, Newton below its target: the tangent's turning decides
            factor, growth = settings.max_tangent_angle / max(angle, 1e-300), settings.regrowth_limit
        if angle > settings.max_tangent_angle:
            factor = min(factor, settings.max_tangent_angle / angle)
        ds *= min(growth, max(0.5, factor))
    return finish(Status.MAX_STEPS, f"stopped after {settings.max_steps} steps at {parameter_name} = {lam:.6g}")


def _detect(cols, special, tangent, det_new, s_new, lam_new):
    """Record turning and branch points between the last recorded point and the new one."""
    if not cols["lam"]:
        return
    i = len(cols["lam"]) - 1
    tl_old, tl_new = cols["tl"][i], tangent[1]
    det_old = cols["det"][i]
    s_old, lam_old = cols["s"][i], cols["lam"][i]
    h = s_new - s_old
    if tl_old * tl_new < 0.0:
        # cubic Hermite lam(s): derivative is quadratic in the local coordinate u in [0, 1]
        ma, mb = tl_old * h, tl_new * h
        roots = hermite_stationary_points(lam_old, lam_new, ma, mb, imag_tol=1e-12)
        u = roots[0] if roots else ma / (ma - mb)
        lam_tp = hermite(lam_old, lam_new, ma, mb, u)
        special.append(SpecialPoint(SpecialPointKind.TURNING_POINT, i, s_old + u * h, float(lam_tp)))
    elif det_old != det_new:
        special.append(SpecialPoint(SpecialPointKind.BRANCH_POINT, i, s_old + 0.5 * h, 0.5 * (lam_old + lam_new)))
