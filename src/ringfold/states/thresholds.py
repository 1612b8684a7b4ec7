"""Where a multiply-covered circle loses stability as the torsional stiffness ratio grows.

Contract: the free circular ring folded to ``theta = pi`` is the three-covered circle of
radius ``R0 / 3`` (SPEC 6, 8). :func:`cover_stability` says, for one model, whether that
state is stable, by a signed indicator: the rod model's ``dM/dtheta`` at ``pi`` on the
folding path (the free ring is stable where it is positive, SPEC 8; symmetric
perturbations), the full-ring model's lowest eigenvalue of the free ring's Hessian with
the rigid motions removed (all perturbations). :func:`stability_threshold` finds the
stiffness ratio ``alpha = EI1 / GJ`` at fixed section aspect ``h / t`` (so ``beta = alpha
(h/t)^2``) where the indicator first changes sign, by a scan and Brent's method, and
the Poisson ratio an isotropic strip would need for it (``alpha = (1 + nu) / (2 lambda)``;
above 0.5 no isotropic material reaches it, the strip then needs its own shear modulus,
:attr:`ringfold.section.Material.shear_modulus_override`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..geometry import CircleRing
from ..results import Model
from ..section import Material, Section

__all__ = ["Threshold", "cover_stability", "material_for_alpha", "stability_threshold"]


def material_for_alpha(section: Section, alpha: float, youngs_modulus: float = 200e9) -> Material:
    """A strip material whose ``alpha = EI1 / GJ`` on ``section`` is ``alpha`` (``E`` fixed, ``G`` set)."""
    G = youngs_modulus * section.I1 / (alpha * section.J)
    return Material(youngs_modulus, 0.3, shear_modulus_override=G)


def cover_stability(model: Model | str, section: Section, alpha: float, *, der_nodes: int = 120) -> float:
    """The signed stability indicator of the three-covered circle (see the module docstring)."""
    model = Model(model)
    material = material_for_alpha(section, alpha)
    if model is Model.ROD:
        from ..fold import fold

        p = fold(CircleRing(), section, material).path
        return float(p.dmoment_ds[-1] / p.dtheta_ds[-1])
    from .der import covered_circle_state

    state = covered_circle_state(CircleRing(), section, material, covers=3, nodes=der_nodes)
    return float(state.lowest_eigenvalues[0])


@dataclass(frozen=True)
class Threshold:
    """Where the three-covered circle loses stability for one model and section aspect."""

    model: Model
    aspect: float
    alpha: float
    poisson_ratio: float       # the isotropic strip's nu for that alpha (>= 0.5: none exists)
    isotropic: bool
    scanned: tuple[tuple[float, float], ...]  # (alpha, indicator) of the scan


def stability_threshold(model: Model | str, aspect: float, *, alphas=np.linspace(0.2, 1.4, 13), xtol: float = 1e-8,
                        indicator: Callable[[float], float] | None = None, der_nodes: int = 120) -> Threshold:
    """The first ``alpha`` of the scan where the three-covered circle's stability indicator
    changes sign, refined by Brent's method (``aspect = h / t``)."""
    from scipy.optimize import brentq

    model = Model(model)
    section = Section(0.5e-3, aspect * 0.5e-3)
    f = indicator or (lambda a: cover_stability(model, section, a, der_nodes=der_nodes))
    values = [(float(a), f(float(a))) for a in alphas]
    for (a0, v0), (a1, v1) in zip(values, values[1:]):
        if v0 > 0.0 >= v1:
            alpha = float(brentq(f, a0, a1, xtol=xtol))
            nu = 2.0 * section.torsion_factor * alpha - 1.0
            return Threshold(model, float(aspect), alpha, nu, bool(nu < 0.5), tuple(values))
    raise ValueError(f"the three-covered circle does not lose stability for alpha in [{alphas[0]:g}, {alphas[-1]:g}] "
                     f"({model.value} model, h/t = {aspect:g})")
