"""
Two models, one ring: the rod and the full ring
===============================================

ringfold folds a ring with two independent models behind the same :func:`~ringfold.fold`:
the symmetric Kirchhoff rod (``model="rod"``, a quarter of the ring) and the discrete
elastic rod of the whole ring (``model="der"``, no symmetry assumed). Where both apply
they must agree; :func:`ringfold.compare.compare` tabulates the differences.
"""

from ringfold import DEROptions, Model, PolygonRing, fold
from ringfold.compare import compare, format_comparison

ring = PolygonRing(sides=6, curvature=0.0)
rod = fold(ring, model=Model.ROD)
der = fold(ring, model=Model.DER, options=DEROptions(nodes=120))

table = compare({"rod": rod, "full ring": der})
print(format_comparison(table))
peak = table.row("peak moment")
print(f"full ring - rod, peak moment: {100 * peak.relative[1]:+.3f} %")

# %%
# The moment curves overlaid, and the folded shapes side by side.

from ringfold.plotting.compare import plot_comparison

fig = plot_comparison({"rod": rod, "full ring": der})
