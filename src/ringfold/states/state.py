"""States of a free ring as data: what a state is, how two are told apart, energy barriers.

Contract: a :class:`State` is an equilibrium of the unloaded ring (SPEC 8) found by some
model, with its energy, stability and the shape quantities of SPEC 4, and its
configuration stored as a one-point :class:`~ringfold.results.FoldResult` (so every
analysis, figure and export of a fold works on a state). :func:`same_state` decides
whether two states are one state up to the ring's symmetries (rotations of the polygon,
reflections, reversal of the arc length), through invariants that do not depend on
where or how the state is placed: energy, turning number and the profile of the bending
and twisting energy along the ring. :func:`barriers` turns the order of states
and folds along computed branches into energy barriers (SPEC 8: the highest energy on
the path to the next state minus the state's own).

What this module does not do: find states (:mod:`ringfold.states.rod`,
:mod:`ringfold.states.der`) or draw them.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..analysis import PLANAR_TOLERANCE, FoldedShape, folded_shape
from ..geometry import CircleRing, CoiledPolygonRing, PolygonRing, Ring
from ..results import FoldPath, FoldResult, FoldStatus, Loading, Model, node_segments

__all__ = ["PROFILE_SAMPLES", "Barrier", "Stability", "State", "StateCatalog", "energy_profile", "same_state",
           "state_configuration", "state_shape", "symmetry_shifts"]

#: Bins of the energy profile along the ring used to tell states apart.
PROFILE_SAMPLES = 360

#: A state with ``U_bar`` below this is the stress-free deployed ring (states' energies
#: are of order one; the rod and full-ring solvers leave ~1e-15 and ~1e-23).
STRESS_FREE = 1e-9

#: Two states are the same when their energy-density profiles differ by less than this
#: (relative L2 distance, minimized over the ring's symmetries). Profiles of one state
#: computed by the two models, or at two meshes, differ by the discretization (a few %
#: at the corners); distinct states with equal energies differ by order one.
PROFILE_TOLERANCE = 0.15


class Stability(enum.Enum):
    """Whether a free-ring state is a strict local energy minimum (rigid motions removed)."""

    STABLE = "stable"
    UNSTABLE = "unstable"
    UNDECIDED = "undecided"  # the model cannot tell (the reason is in State.stability_basis)


@dataclass(frozen=True)
class State:
    """One equilibrium of the unloaded ring.

    Attributes
    ----------
    model : Model
        The model that found it.
    energy_bar : float
        ``U R0 / GJ`` of the whole ring.
    stability : Stability
    stability_basis : str
        How the stability was decided (e.g. "lowest eigenvalues of the free-ring Hessian").
    lowest_eigenvalues : tuple of float
        Lowest eigenvalues of the free ring's Hessian with the rigid motions removed
        (normalized like the energy); empty when the model has none.
    shape : FoldedShape
        Loops, turning number, packing ratio, straightness, planarity, self-contact.
    configuration : FoldResult
        The state as a one-point fold result (``path.theta`` the bending angle where it
        lies on a folding branch, NaN for a state found without one).
    found_by : tuple of str
        How it was found, in words (each route that reached it).
    model_energies : tuple of (Model, float)
        ``U_bar`` of this state by every model that found it (the state's own model
        first), and its stability by each in ``model_stabilities``.
    """

    model: Model
    energy_bar: float
    stability: Stability
    stability_basis: str
    lowest_eigenvalues: tuple[float, ...]
    shape: FoldedShape
    configuration: FoldResult = field(repr=False)
    found_by: tuple[str, ...] = ()
    model_energies: tuple[tuple[Model, float], ...] = ()
    model_stabilities: tuple[tuple[Model, Stability], ...] = ()

    def __post_init__(self) -> None:
        if not self.model_energies:
            object.__setattr__(self, "model_energies", ((self.model, self.energy_bar),))
        if not self.model_stabilities:
            object.__setattr__(self, "model_stabilities", ((self.model, self.stability),))

    @property
    def theta(self) -> float:
        return float(self.configuration.path.theta[0])

    @property
    def planar(self) -> bool:
        """Flat to :data:`ringfold.analysis.PLANAR_TOLERANCE` (loops and packing need a plane)."""
        return self.shape.planarity <= PLANAR_TOLERANCE

    @property
    def loops(self) -> int | None:
        """Loops (``|turning number|`` in the state's plane); ``None`` for a non-planar state."""
        return self.shape.loops if self.planar else None

    @property
    def packing_ratio(self) -> float | None:
        """Filled area over the deployed area; ``None`` for a non-planar state."""
        return self.shape.packing_ratio if self.planar else None

    @property
    def label(self) -> str:
        """A short human label (``"3 loops, stable, U = 9.894"``, ``"non-planar, unstable, ..."``)."""
        loops = "non-planar" if self.loops is None else f"{self.loops} loop" + ("" if self.loops == 1 else "s")
        return f"{loops}, {self.stability.value}, U = {self.energy_bar:.4g}"


@dataclass(frozen=True)
class Barrier:
    """The energy barrier from state ``start`` to its neighbour ``end`` along a branch.

    ``height`` is the largest energy on the branch between them minus ``start``'s energy
    (SPEC 8), both on the branch (one discretization), in units of ``GJ / R0``; ``peak``
    is that largest energy.
    """

    start: int
    end: int
    height: float
    peak: float
    branch: int


@dataclass(frozen=True)
class StateCatalog:
    """Every state found for one ring, each physically distinct state once.

    Attributes
    ----------
    ring, section, material
        What was analysed.
    states : tuple of State
        Distinct states, by increasing energy.
    barriers : tuple of Barrier
        Between neighbours along the computed branches.
    notes : tuple of str
        What the search covered and what it cannot see (e.g. the symmetric rod model sees
        only states with the ring's two mirror symmetries).
    seconds : float
        Wall time of the search.
    """

    ring: Ring
    section: object
    material: object
    states: tuple[State, ...]
    barriers: tuple[Barrier, ...] = ()
    notes: tuple[str, ...] = ()
    seconds: float = 0.0

    @property
    def stable(self) -> tuple[State, ...]:
        return tuple(s for s in self.states if s.stability is Stability.STABLE)

    def barrier(self, start: int, end: int) -> Barrier | None:
        for b in self.barriers:
            if (b.start, b.end) == (start, end):
                return b
        return None

    def to_dict(self) -> dict:
        """Plain data (JSON): every state's quantities, the barriers, the notes.

        A quantity a state does not support is ``None`` with its reason in the state's
        ``null_reasons`` (loops and packing of a non-planar state; eigenvalues of a model
        that has none; the bending angle of a state found off the folding branches).
        """
        from ..io import json_ready

        states = []
        for k, st in enumerate(self.states):
            reasons = {}
            if st.loops is None:
                why = (f"the state is not planar (planarity {st.shape.planarity:.3g} above "
                       f"{PLANAR_TOLERANCE:g}): it has no plane to count loops or fill")
                reasons.update(loops=why, packing_ratio=why)
            if not st.lowest_eigenvalues:
                reasons["lowest_eigenvalues"] = (f"the {st.model.value} model has no free-ring Hessian; its stability "
                                                 "is from the folding path")
            theta = st.theta if math.isfinite(st.theta) else None
            if theta is None:
                reasons["theta"] = "found from a seed, not on a folding branch"
            states.append({
                "index": k, "label": st.label, "model": st.model.value, "energy_bar": st.energy_bar,
                "stability": st.stability.value, "stability_basis": st.stability_basis,
                "lowest_eigenvalues": list(st.lowest_eigenvalues) or None, "loops": st.loops,
                "packing_ratio": st.packing_ratio, "turning_number": st.shape.turning_number,
                "planarity": st.shape.planarity,
                "straight_sides": st.shape.straight_sides if st.planar else None,
                "self_intersecting": st.shape.self_intersecting if st.planar else None, "theta": theta,
                "energies_by_model": {m.value: e for m, e in st.model_energies},
                "stability_by_model": {m.value: v.value for m, v in st.model_stabilities},
                "found_by": list(st.found_by), "null_reasons": reasons})
        return json_ready({
            "ring": self.ring.description, "section": {"t_mm": self.section.thickness * 1e3,
                                                       "h_mm": self.section.height * 1e3},
            "material": {"E_GPa": self.material.youngs_modulus / 1e9, "nu": self.material.poisson_ratio},
            "states": states, "stable": [k for k, st in enumerate(self.states) if st.stability is Stability.STABLE],
            "barriers": [{"from": b.start, "to": b.end, "height": b.height, "peak_energy_bar": b.peak,
                          "branch": b.branch} for b in self.barriers],
            "notes": list(self.notes), "seconds": self.seconds})


def energy_profile(result: FoldResult, index: int = 0, samples: int = PROFILE_SAMPLES) -> np.ndarray:
    """The bending and twisting energy along the ring at path point ``index``, in bins.

    The density ``(alpha (k1 - k1_0)^2 + beta k2^2 + k3^2) / 2`` (curvatures normalized
    by ``R0``, ``k1_0`` the model's own rest curvature at its nodes:
    ``model_data["natural_curvature_bar"]`` when the model has one, else the ring's, at
    a joint that of the segment the node belongs to),
    averaged over ``samples`` equal bins of arc length from loading point ``A`` (from its
    periodic trapezoidal integral, so that sharp corners sampled by different meshes give
    the same bins). In units of ``GJ / R0^2``. Independent of where the state sits in
    space and of the sign conventions of frames.
    """
    ring = result.ring
    R0 = ring.R0
    k = result.curvature_bar[index]
    k10 = result.model_data.get("natural_curvature_bar")
    if k10 is None:
        # a node at a joint carries the curvature of the segment it was computed in: since
        # the bending moment, alpha (k1 - k1_0), is continuous there, that segment's k1_0 is
        # the one of the two closer to the node's k1
        eps = 1e-9 * ring.length
        before, after = ring.natural_curvature(result.node_s - eps) * R0, ring.natural_curvature(result.node_s + eps) * R0
        k10 = np.where(np.abs(k[:, 0] - before) < np.abs(k[:, 0] - after), before, after)
    st = result.stiffness
    e = 0.5 * (st.alpha * (k[:, 0] - k10) ** 2 + st.beta * k[:, 1] ** 2 + k[:, 2] ** 2)
    s = np.append(result.node_s, result.node_s[0] + ring.length)
    e = np.append(e, e[0])
    cumulative = np.concatenate([[0.0], np.cumsum(0.5 * (e[1:] + e[:-1]) * np.diff(s))])
    edges = result.node_s[0] + np.linspace(0.0, ring.length, samples + 1)
    return np.diff(np.interp(edges, s, cumulative)) / (ring.length / samples)


def symmetry_shifts(ring: Ring, samples: int = PROFILE_SAMPLES) -> tuple[int, ...]:
    """Sample shifts of the energy-density profile that the ring's rotations produce."""
    if isinstance(ring, CircleRing) and ring.layers == 1:
        return tuple(range(samples))
    if isinstance(ring, PolygonRing | CoiledPolygonRing):
        order = ring.sides if isinstance(ring, PolygonRing) else ring.sides * ring.layers
        step = samples / order
        return tuple(sorted({int(round(k * step)) % samples for k in range(order)}))
    if ring.has_double_mirror_symmetry:
        return (0, samples // 2)
    return (0,)


def _profile_distance(a: np.ndarray, b: np.ndarray, shifts: tuple[int, ...]) -> float:
    scale = max(float(np.linalg.norm(a)), float(np.linalg.norm(b)), 1e-300)
    best = math.inf
    for candidate in (b, b[::-1]):  # the reversal of the arc length (and the mirror images)
        for shift in shifts:
            best = min(best, float(np.linalg.norm(a - np.roll(candidate, shift))) / scale)
    return best


def same_state(a: State, b: State, *, energy_rtol: float = 1e-3, profile_tol: float = PROFILE_TOLERANCE) -> bool:
    """Whether ``a`` and ``b`` are one physical state up to the ring's symmetries.

    The same energy (to ``energy_rtol``), the same turning number (rounded), and
    energy-density profiles that coincide after one of the ring's rotations and possibly a
    reversal (to ``profile_tol``).
    """
    ea, eb = a.energy_bar, b.energy_bar
    if max(abs(ea), abs(eb)) <= STRESS_FREE:
        return True  # both the deployed, stress-free ring
    if abs(ea - eb) > energy_rtol * max(abs(ea), abs(eb)):
        return False
    if a.planar != b.planar or (a.planar and round(abs(a.shape.turning_number)) != round(abs(b.shape.turning_number))):
        return False
    pa, pb = energy_profile(a.configuration), energy_profile(b.configuration)
    return _profile_distance(pa, pb, symmetry_shifts(a.configuration.ring)) <= profile_tol


def state_configuration(*, model: Model, ring: Ring, section, material, options, stiffness, theta: float,
                        moment_bar: float, energy_bar: float, residual: float, frame_error: float, node_s: np.ndarray,
                        points: np.ndarray, frames: np.ndarray, curvature_bar: np.ndarray,
                        lowest_eigenvalue: float | None = None, model_data: dict | None = None) -> FoldResult:
    """A state as a one-point :class:`FoldResult` (``theta`` NaN: not on a folding branch).

    ``node_s`` (m, from loading point ``A``), ``points`` (m), ``frames`` and
    ``curvature_bar`` (``k R0``) per node; the slopes along the path are NaN (a state is
    a point, not a path).
    """
    one = np.ones(1)
    path = FoldPath(theta=np.array([theta], dtype=float), moment_bar=np.array([moment_bar], dtype=float),
                    energy_bar=np.array([energy_bar], dtype=float), dtheta_ds=one * math.nan,
                    dmoment_ds=one * math.nan, denergy_ds=one * math.nan, arclength=np.zeros(1),
                    stability_parity=np.zeros(1, dtype=int), residual_norm=np.array([residual], dtype=float),
                    frame_error=np.array([frame_error], dtype=float), iterations=np.zeros(1, dtype=int),
                    lowest_eigenvalue=None if lowest_eigenvalue is None else np.array([lowest_eigenvalue]))
    return FoldResult(ring=ring, section=section, material=material, loading=Loading(), model=model, options=options,
                      continuation=None, stiffness=stiffness, path=path, special_points=[],
                      status=FoldStatus.COMPLETED, message="an unloaded state", wall_seconds=0.0, node_s=node_s,
                      node_segment=node_segments(ring, node_s), points=points[None], frames=frames[None],
                      curvature_bar=curvature_bar[None], model_data=dict(model_data or {}))


#: A configuration with more nodes is thinned to every k-th node for its shape (loops,
#: packing, contacts): the filled area's arrangement of nearly coincident strands grows
#: with the node count, while the shape's quantities do not change beyond the plot scale.
SHAPE_NODES = 320


def state_shape(configuration: FoldResult) -> FoldedShape:
    """:func:`ringfold.analysis.folded_shape` of a state's one-point configuration
    (thinned to about :data:`SHAPE_NODES` nodes)."""
    n = len(configuration.node_s)
    step = max(1, n // SHAPE_NODES)
    if step > 1:
        keep = np.arange(0, n, step)
        configuration = replace(configuration, node_s=configuration.node_s[keep],
                                node_segment=configuration.node_segment[keep],
                                points=configuration.points[:, keep], frames=configuration.frames[:, keep],
                                curvature_bar=configuration.curvature_bar[:, keep])
    return folded_shape(configuration, 0)
