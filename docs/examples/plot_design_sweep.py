"""
A small design sweep over the hexagon's curvature
=================================================

:func:`ringfold.sweep.run_sweep` folds every design of a space and stores the
summaries in one NetCDF file (one entry per design). Here: the hexagon at seven
curvatures strictly inside its admissible range, folded one after the other in this
process (``backend="serial"``; the command line's ``ringfold sweep`` uses a local Dask
cluster by default). The store is written to a temporary folder.
"""

import tempfile
from pathlib import Path

from ringfold import admissible_curvature_range
from ringfold.sweep import GridSpace, run_sweep

low, high = admissible_curvature_range(6)
print(f"admissible curvature of the hexagon: [{low:.4f}, {high:.4f}]")

space = GridSpace({"curvature": {"admissible": 7}}, fixed={"sides": 6, "model": "rod"})
folder = Path(tempfile.mkdtemp(prefix="ringfold-sweep-"))
outcome = run_sweep(space, folder / "hexagon.nc", backend="serial")
ds = outcome.dataset

print(f"{outcome.computed} designs folded, {outcome.reused} reused, {outcome.seconds:.1f} s")
for c, packing, peak, state in zip(ds["curvature"].values, ds["packing_ratio"].values,
                                   ds["peak_moment"].values, ds["state"].values):
    print(f"c = {c:+.3f}: packing {100 * packing:5.2f} %, peak M_bar {peak:.3f}, {state}")

# %%
# The design map: packing ratio, peak moment and classification against the
# curvature (a heat map when two parameters vary).

from ringfold.plotting.design_maps import design_map

fig = design_map(ds)

# %%
# Running the same sweep again reuses the journaled designs: nothing is folded twice.

again = run_sweep(space, folder / "hexagon.nc", backend="serial")
print(f"second run: {again.computed} folded, {again.reused} reused")
