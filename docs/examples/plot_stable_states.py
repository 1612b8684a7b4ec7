"""
The stable states of the straight hexagon
=========================================

:func:`ringfold.states.catalog.state_catalog` lists the equilibria of the *unloaded*
ring that it finds, each once up to the ring's symmetries: the zeros of the moment on the
rod model's branches, and the full-ring model's Newton solutions from seeds (the
inverted ring, three and five loops). A state is stable when the free ring's Hessian,
without the six rigid motions, is positive definite.
"""

from ringfold import PolygonRing
from ringfold.states.catalog import state_catalog

catalog = state_catalog(PolygonRing(sides=6, curvature=0.0))

print(f"{len(catalog.states)} states, {len(catalog.stable)} stable, found in {catalog.seconds:.1f} s")
for k, state in enumerate(catalog.states):
    eig = ", ".join(f"{v:.3g}" for v in state.lowest_eigenvalues[:2]) or "none"
    packing = "-" if state.packing_ratio is None else f"{100 * state.packing_ratio:.2f} %"
    print(f"{k}: {state.label:40s} packing {packing:>8s}  lowest eigenvalues {eig}")

# %%
# The barriers between neighbouring states along the folding path: the height is the
# highest energy on the path between the two states minus the energy of the first.

for b in catalog.barriers:
    print(f"from state {b.start} to state {b.end}: barrier {b.height:.4f} (peak U_bar {b.peak:.4f})")

# %%
# Every state's shape in its own plane (solid: stable, dashed: unstable), and the
# energy levels with the barriers.

from ringfold.plotting.states import plot_levels, plot_state_gallery

gallery = plot_state_gallery(catalog)
levels = plot_levels(catalog)
