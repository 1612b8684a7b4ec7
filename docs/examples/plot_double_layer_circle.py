"""
A double-layer ring folds into four loops
=========================================

A double-layer (coiled) ring is one strip that runs twice round the same circle, the two
layers a strip height ``h`` apart out of plane. It has no two mirror symmetries through
its loading points, so the symmetric rod model does not apply: it is folded here by the
full-ring model (a discrete elastic rod of the whole ring, ``model="der"``), on a coarse
mesh so that the example runs in seconds. The known answer: the ring ends as a circle of
half the radius covered four times, so its packing ratio is ``1/4``.
"""

import numpy as np

from ringfold import CircleRing, DEROptions, fold, summarize

ring = CircleRing(layers=2)
result = fold(ring, options=DEROptions(nodes=80))  # the model follows from the options
summary = summarize(result)

print(f"{ring.description}: model {result.model.value}, {len(result.node_s)} nodes, {summary.status}")
print(f"folded: {summary.loops} loops, packing ratio {summary.packing_ratio:.4f} (1/4 = 0.25), "
      f"state {summary.state.value}")

folded = result.configuration(-1)
centre = folded.points.mean(axis=0)
radius = np.linalg.norm((folded.points - centre)[:, 1:], axis=1) / ring.R0  # in the E2-E3 plane
print(f"folded radius / R0 from {radius.min():.4f} to {radius.max():.4f} (1/2 expected)")

# %%
# The full-ring model also computes the lowest eigenvalue of the constrained Hessian at
# every path point (``result.path.lowest_eigenvalue``): the path is stable under angle
# control where it is positive.

eig = result.path.lowest_eigenvalue
print(f"lowest eigenvalue along the path: min {np.nanmin(eig):.3g}, at the end {eig[-1]:.3g}")

# %%
# The moment and energy curves, and the ring at five bending angles. The two layers
# are drawn as one centreline that runs round twice.

import matplotlib.pyplot as plt

from ringfold.plotting import plot_energy, plot_moment, plot_snapshots

fig, (ax_m, ax_u) = plt.subplots(1, 2, figsize=(8.0, 3.2), layout="constrained")
plot_moment(result, ax=ax_m)
plot_energy(result, ax=ax_u)

snapshots = plot_snapshots(result)
