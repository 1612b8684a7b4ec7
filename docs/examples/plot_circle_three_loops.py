"""
The circle folds into a three-covered circle
============================================

A circular ring of radius ``R0`` bent by ``theta = pi`` at two opposite points ends as a
circle of radius ``R0 / 3`` covered three times. That state is known in closed form: its
curvature is three times the natural one everywhere, no force acts, and its energy is
``U_bar = 4 pi alpha`` (with ``alpha = EI1 / GJ``); the packing ratio is ``1/9``. The
computed fold is checked against those values below.
"""

import math

import numpy as np

from ringfold import CircleRing, fold, summarize

result = fold(CircleRing())  # the default specimen: R0 = 0.2 m, t = 0.5 mm, h = 2 mm, steel
summary = summarize(result)
alpha = result.stiffness.alpha

print(f"alpha = EI1/GJ = {alpha:.4f}, beta = EI2/GJ = {result.stiffness.beta:.3f}")
print(f"U_bar(pi) = {summary.energy_at_pi:.6f}, 4 pi alpha = {4 * math.pi * alpha:.6f}")
print(f"packing ratio = {summary.packing_ratio:.5f}, 1/9 = {1 / 9:.5f}")
print(f"loops: {summary.loops}, moment at pi: {summary.moment_at_end:.1e}, state: {summary.state.value}")

# %%
# The radius of the folded loops
# ------------------------------
# ``result.configuration(-1)`` is the whole ring at the last path point: its centreline
# (``points``, shape ``(n, 3)``, metres) and material frames. The distance of the
# centreline from its centre is ``R0 / 3`` everywhere.

folded = result.configuration(-1)
centre = folded.points.mean(axis=0)
radius = np.linalg.norm(folded.points - centre, axis=1) / result.ring.R0
print(f"folded radius / R0: min {radius.min():.5f}, max {radius.max():.5f} (1/3 = {1 / 3:.5f})")

# %%
# The curves and the shapes
# -------------------------
# :func:`~ringfold.plotting.plot_fold_report` draws the four standard panels in one
# figure: moment, energy, shapes and a 3D view of the folded ring.

from ringfold.plotting import plot_fold_report

report = plot_fold_report(result)
