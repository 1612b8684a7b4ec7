"""
The concave hexagon: snapping point, energy and three straight loops
====================================================================

The source study's concave hexagon has sides that bow inward with the normalized
curvature ``c = R0 / Rn = -1.8``. It is folded here with the default specimen (``R0 =
200 mm``, ``t = 0.5 mm``, ``h = 2 mm``, ``rc = 5 mm``, steel) and the default model, the
symmetric Kirchhoff rod.
"""

import numpy as np

from ringfold import Material, PolygonRing, Section, fold, summarize

ring = PolygonRing(sides=6, curvature=-1.8, R0=0.2, corner_radius=5e-3)  # SI units
result = fold(ring, Section(thickness=0.5e-3, height=2e-3), Material(200e9, 0.3))
summary = summarize(result)

print(f"{ring.description}: {summary.status}, {len(result.path)} path points")
print(f"snapping point: M_bar = {summary.peak_moment:.4f} at theta = {summary.theta_at_peak:.4f} rad")
print(f"U_bar(pi) = {summary.energy_at_pi:.4f} (force-free folded state: {summary.energy_at_pi_force_free:.4f})")
print(f"classification: {summary.state.value}, bistable: {summary.bistable}")
print(f"folded: {summary.loops} loops, straight sides: {summary.straight_sides}, "
      f"packing ratio {100 * summary.packing_ratio:.2f} %")

# %%
# Moment and energy against the bending angle
# -------------------------------------------
# ``M_bar = M R0 / GJ`` is the twisting moment at a loading point, ``U_bar = U R0 / GJ``
# the strain energy of the whole ring. The moment peaks at the snapping point (the
# triangle): under moment control the ring snaps there. It then turns negative and
# comes back to zero at ``theta = pi``; the energy has its second minimum there. The
# plotting functions draw into axes you give them, so they combine with pyplot.

import matplotlib.pyplot as plt

from ringfold.plotting import plot_energy, plot_moment

fig, (ax_m, ax_u) = plt.subplots(1, 2, figsize=(8.0, 3.2), layout="constrained")
plot_moment(result, ax=ax_m)
plot_energy(result, ax=ax_u)

# %%
# The energy and the moment are work-conjugate: on the symmetric single-layer path the
# two loading corners each take the moment ``M``, so ``dU_bar/dtheta = 4 M_bar``. The
# path stores both columns independently; integrating the moment over the path (Simpson's
# rule on the path points) recovers the energy gained from flat to folded.

from scipy.integrate import simpson

p = result.path
work = simpson(4 * p.moment_bar, x=p.theta)
gained = p.energy_bar[-1] - p.energy_bar[0]
print(f"integral of 4 M_bar dtheta = {work:.6f}, U_bar(pi) - U_bar(0) = {gained:.6f}, "
      f"rel. difference {abs(work / gained - 1):.1e}")

# %%
# The deployed and the folded ring
# --------------------------------
# Lengths in units of ``R0``. The folded ring is three loops on top of each other; with
# ``c = -1.8`` the loops' sides are (nearly) straight, which is why this design packs
# so small.

from ringfold.plotting import plot_shapes, plot_snapshots

shapes = plot_shapes(result)

# %%
# Isometric views along the path, at five bending angles from flat to folded:

snapshots = plot_snapshots(result)

# %%
# Dimensional values
# ------------------
# ``result.moment`` and ``result.energy`` undo the normalization with the section's
# ``GJ`` and ``R0``:

print(f"GJ = {result.stiffness.GJ:.4g} N m^2, peak moment {np.max(result.moment) * 1e3:.3f} N mm, "
      f"energy at pi {result.energy[-1] * 1e3:.3f} mJ")
