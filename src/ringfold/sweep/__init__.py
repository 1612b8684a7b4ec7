"""Design-space sweeps: spaces as data, one fold per design, a crash-safe store, Dask.

Modules, from the top: :mod:`~ringfold.sweep.runner` (:func:`run_sweep` and its
:class:`Backend`), :mod:`~ringfold.sweep.backend` (the only module of the package that
imports Dask; loaded only when a sweep runs on a cluster), :mod:`~ringfold.sweep.store`
(the journal and the NetCDF store), :mod:`~ringfold.sweep.evaluate` (one design: its
specifications, key, fold and record), :mod:`~ringfold.sweep.space` (designs, settings,
grids and random samples). Design maps are drawn by :mod:`ringfold.plotting.design_maps`,
inverse design is :mod:`ringfold.studies.inverse`.
"""

from .evaluate import SUMMARY_REVISION, design_key, design_specs, evaluate_design, fast_summary
from .runner import Backend, SweepOutcome, run_sweep
from .space import (DESIGN_PARAMETERS, SWEEP_MODELS, Design, GridSpace, RandomSpace, SummaryMode, SweepSettings,
                    parse_axis, space_from_dict, space_from_file)
from .store import STORE_FIELDS, build_dataset, load_store, parts_folder, read_parts, save_store, write_part

__all__ = [
    "DESIGN_PARAMETERS",
    "STORE_FIELDS",
    "SUMMARY_REVISION",
    "SWEEP_MODELS",
    "Backend",
    "Design",
    "GridSpace",
    "RandomSpace",
    "SummaryMode",
    "SweepOutcome",
    "SweepSettings",
    "build_dataset",
    "design_key",
    "design_specs",
    "evaluate_design",
    "fast_summary",
    "load_store",
    "parse_axis",
    "parts_folder",
    "read_parts",
    "run_sweep",
    "save_store",
    "space_from_dict",
    "space_from_file",
    "write_part",
]
