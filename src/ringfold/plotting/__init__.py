"""The plotting layer: every matplotlib figure of the package, and nothing else.

Modules: :mod:`~ringfold.plotting.fold` (one fold: moment, energy, shapes, 3D snapshots),
:mod:`~ringfold.plotting.study` (a study: shape grid, curves, packing, snapshot grid,
animations), :mod:`~ringfold.plotting.design_maps` (sweeps), :mod:`~ringfold.plotting.compare`
(models side by side) and :mod:`~ringfold.plotting.style` (the shared style). Figures read
stored results; nothing here folds. No module outside this package imports matplotlib.

>>> from ringfold.plotting import save_figures       # doctest: +SKIP
>>> save_figures(result, "figures/")                 # doctest: +SKIP
"""

from .fold import plot_energy, plot_fold_report, plot_moment, plot_shapes, plot_snapshots, save_figures
from .style import ENERGY_LABEL, MOMENT_LABEL, THETA_LABEL, find_artists

__all__ = ["ENERGY_LABEL", "MOMENT_LABEL", "THETA_LABEL", "find_artists", "plot_energy", "plot_fold_report",
           "plot_moment", "plot_shapes", "plot_snapshots", "save_figures"]
