"""
The figures every command draws
===============================

The figures of ``ringfold fold``, ``ringfold study`` and the full-ring model share one
style: a ring is drawn in its own best-fit plane, centred on its centroid, in units of
``R0`` and with equal aspect; curves come from the path's cubic Hermite interpolant (the
path carries its derivatives), so the moment has no kinks between path points; every
figure is titled with the design that was run. This example draws the figures the
command line writes, for the source study's concave hexagon and the double-layer square,
and those of a three-ring study (rod model only, to run in seconds). The
:doc:`../figure_style` page shows them beside the figures as drawn before.
"""

import tempfile

import matplotlib.pyplot as plt

from ringfold import DEROptions, PolygonRing, fold, summarize
from ringfold.geometry import CoiledPolygonRing
from ringfold.plotting import plot_energy, plot_moment, plot_shapes, plot_snapshots

hexagon = fold(PolygonRing(6, -1.8))
print(f"{hexagon.ring.description}: {len(hexagon.path)} path points, "
      f"{summarize(hexagon).loops} loops at theta = pi")
moment = plot_moment(hexagon)
energy = plot_energy(hexagon)
shapes = plot_shapes(hexagon)
snapshots = plot_snapshots(hexagon)

# %%
# The double-layer square with the full-ring model: the folded ring, centred in its
# panel, and the snapshots along the path.

square = fold(CoiledPolygonRing(4, 2, -1.0), options=DEROptions(nodes=240))
print(f"{square.ring.description}: {summarize(square).loops} loops, "
      f"packing ratio {summarize(square).packing_ratio:.3f}")
square_shapes = plot_shapes(square)
square_snapshots = plot_snapshots(square)

# %%
# A study's figures: the folded shapes on one grid, the moment and energy curves of
# every ring, the packing ratio against the curvature and the isometric snapshots.

from ringfold.plotting.study import plot_moment_energy, plot_packing, plot_shape_grid, plot_snapshot_grid
from ringfold.results import Model
from ringfold.studies import builtin_study, run_study

study = builtin_study("hexagon").reduced(["c = -2.1", "c = -1.8", "c = 0"], models=[Model.ROD])
with tempfile.TemporaryDirectory() as folder:
    run = run_study(study, folder, workers=1)
print(f"study {study.name}: {len(run.outcomes)} folds")
grid = plot_shape_grid(run)
curves = plot_moment_energy(run)
packing = plot_packing(run)
study_snapshots = plot_snapshot_grid(run)
plt.show()
