"""What the designer sends back about a stored fold: JSON payloads and downloadable files.

Contract: pure functions of a computed :class:`~ringfold.results.FoldResult` (nothing
here folds), split by cost so that the curves reach the page first:

- :func:`curves_payload` (about a millisecond): the path columns ``theta``,
  ``M_bar``, ``U_bar`` at full precision and the snapping point
  (:func:`ringfold.analysis.snapping_point`);
- :func:`analysis_payload` (0.1-0.3 s, dominated by the folded shape's analysis): the
  summary (:func:`ringfold.analysis.summarize`, with its ``null_reasons``), the folded
  shape in its own plane (:func:`ringfold.plotting.study.folded_outline`), the deployed
  ring, and the 3D view's frames (:func:`ringfold.report.view3d.interactive_view_data`);
- :func:`states_payload` (in the catalog job's worker process): a state catalog's
  :meth:`~ringfold.states.state.StateCatalog.to_dict` with each state's outline in its
  own plane (:func:`ringfold.plotting.study.folded_outline`, thinned to at most
  :data:`MAX_OUTLINE_POINTS` points);
- :func:`download`: the files of ``ringfold fold`` generated in memory (the JSON
  summary through :func:`ringfold.io.summary_to_json`, the curves through
  :func:`ringfold.io.curves_csv`, NetCDF through :func:`ringfold.export.to_dataset`,
  PNG figures through :mod:`ringfold.plotting`), never written to disk.

Numbers are JSON-ready (:func:`ringfold.io.json_ready`: NaN and infinities are ``null``);
floats keep every digit (Python's shortest round-trip repr), so the page holds exactly
the numbers ``ringfold fold`` computes (the 3D view's frames are rounded to 1e-4 ``R0`` by
:func:`~ringfold.report.view3d.interactive_view_data`, the states' outlines to
:data:`OUTLINE_DECIMALS` decimals of ``R0``: they are for the eye). Lengths of
shapes are in units of ``R0``.
"""

from __future__ import annotations

import io
from dataclasses import dataclass

from .. import analysis
from ..io import json_ready
from ..results import FoldResult

__all__ = ["DOWNLOADS", "MAX_OUTLINE_POINTS", "OUTLINE_DECIMALS", "Download", "analysis_payload", "curves_payload",
           "download", "notes_of", "states_payload", "thinned_outline"]

#: Most points of a state's outline sent to the page (the first point repeated at the end
#: included): a state at the catalog's 960 nodes has a 3841-point closed centreline.
MAX_OUTLINE_POINTS = 400

#: Decimals of ``R0`` the outlines keep (1e-6 ``R0``: far below a pixel of the small plots).
OUTLINE_DECIMALS = 6

#: Figures offered for download (``report`` is :func:`ringfold.plotting.plot_fold_report`,
#: the others the figures ``ringfold fold`` writes).
FIGURES = ("moment", "energy", "shapes", "snapshots", "report")

#: Every downloadable file: name -> media type.
DOWNLOADS = {
    "summary.json": "application/json",
    "curves.csv": "text/csv; charset=utf-8",
    "fold.nc": "application/x-netcdf",
    **{f"{name}.png": "image/png" for name in FIGURES},
}


@dataclass(frozen=True)
class Download:
    """A generated file: its bytes, media type and the name to save it under."""

    content: bytes
    media_type: str
    filename: str


def notes_of(result: FoldResult, nodes: int | None) -> list[str]:
    """What the model changed of the values asked for (reported, never silent).

    The full-ring mesh puts a node at every joint and resolves the corners, so it may use
    more nodes than asked (``nodes``); the note says how many it used.
    """
    used = result.model_data.get("nodes")
    if nodes is not None and used is not None and used != nodes:
        return [f"nodes {nodes}: the full-ring mesh needs {used} nodes (a node at every joint and at most "
                f"{result.options.max_edge_turning:g} rad of natural turning per edge in the corners); used {used}"]
    return []


def curves_payload(result: FoldResult) -> dict:
    """The curves and the snapping point: what the page redraws first.

    Returns
    -------
    dict
        ``{"description", "model", "status", "stop_reason", "message", "wall_seconds",
        "curves": {"theta", "moment_bar", "energy_bar"}, "snapping_point"}``;
        ``snapping_point`` is ``{"theta", "moment_bar", "energy_bar", "interior"}`` or
        ``None`` for an empty path (``interior`` is false when the moment has no interior
        maximum: then there is no snap, and the point is the path's largest moment).
    """
    p = result.path
    snap = analysis.snapping_point(result) if len(p) else None
    return json_ready({
        "description": result.ring.description,
        "model": result.model.value,
        "status": result.status.outcome,
        "stop_reason": result.status.value,
        "message": result.message,
        "wall_seconds": result.wall_seconds,
        "curves": {"theta": p.theta.tolist(), "moment_bar": p.moment_bar.tolist(),
                   "energy_bar": p.energy_bar.tolist()},
        "snapping_point": None if snap is None else {
            "theta": snap.theta, "moment_bar": snap.moment_bar, "energy_bar": snap.energy_bar,
            "interior": snap.interior},
    })


def _outline(points) -> dict:
    return {"u": points[:, 0].tolist(), "v": points[:, 1].tolist()}


def analysis_payload(result: FoldResult, notes: list[str] | None = None) -> dict:
    """The summary, the folded shape in its plane, the deployed ring and the 3D view.

    Parameters
    ----------
    result
        A stored fold.
    notes
        Values the model changed (:func:`notes_of`), added to the summary as ``notes``
        like ``ringfold fold --json`` does.

    Returns
    -------
    dict
        ``{"summary", "folded", "deployed", "view"}``: ``summary`` is
        :meth:`ringfold.analysis.FoldSummary.to_dict` (JSON-ready, with
        ``null_reasons``); ``folded`` the closed outline at the end of the path in its
        best-fit plane, ``{"u", "v", "theta"}`` in units of ``R0``; ``deployed`` the
        flat ring in the ``E2-E3`` plane, ``{"u", "v"}``; ``view`` the 3D view's data
        (:func:`ringfold.report.view3d.interactive_view_data`: centred centrelines at 49
        angles). ``folded``, ``deployed`` and ``view`` are ``None`` for an empty path.
    """
    from ..plotting.study import folded_outline
    from ..plotting.style import closed_centreline
    from ..report.view3d import interactive_view_data

    summary = analysis.summarize(result).to_dict()
    if notes:
        summary["notes"] = list(notes)
    out = {"summary": summary, "folded": None, "deployed": None, "view": None}
    if len(result.path):
        folded = _outline(folded_outline(result, -1))
        folded["theta"] = float(result.path.theta[-1])
        deployed = closed_centreline(result, 0)
        out["folded"] = folded
        out["deployed"] = _outline(deployed[:, 1:])
        out["view"] = interactive_view_data(result.ring.description, {result.model: result})
    return json_ready(out)


def thinned_outline(outline, max_points: int = MAX_OUTLINE_POINTS):
    """Every ``k``-th point of a closed outline (``(m+1, 2)``, last = first), closed again, at most ``max_points``."""
    import math

    import numpy as np

    open_part = outline[:-1]
    step = max(1, math.ceil(len(open_part) / (max_points - 1)))
    kept = open_part[::step]
    return np.vstack([kept, kept[:1]])


def states_payload(catalog) -> dict:
    """A state catalog for the page: :meth:`~ringfold.states.state.StateCatalog.to_dict` and outlines.

    Parameters
    ----------
    catalog
        A :class:`ringfold.states.state.StateCatalog`.

    Returns
    -------
    dict
        The catalog's ``to_dict()`` (``ring``, ``section``, ``material``, ``states``,
        ``stable``, ``barriers``, ``notes``, ``seconds``) whose every state also has
        ``outline``: its closed centreline in its own best-fit plane
        (:func:`ringfold.plotting.study.folded_outline` of its one-point configuration;
        a projection for a non-planar state), a list of ``[u, v]`` in units of ``R0``,
        thinned by :func:`thinned_outline` and rounded to :data:`OUTLINE_DECIMALS`.
    """
    from ..plotting.study import folded_outline

    doc = catalog.to_dict()
    for entry, state in zip(doc["states"], catalog.states, strict=True):
        # + 0.0 turns the -0.0 of rounding into 0.0
        outline = thinned_outline(folded_outline(state.configuration, 0)).round(OUTLINE_DECIMALS) + 0.0
        entry["outline"] = json_ready(outline.tolist())
    return doc


def _png(figure) -> bytes:
    from ..plotting.style import SAVE_DPI

    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=SAVE_DPI)
    figure.clear()  # bare figures are not in pyplot's registry: clearing releases them
    return buffer.getvalue()


def download(result: FoldResult, name: str, *, stem: str, notes: list[str] | None = None) -> Download:
    """The file ``name`` (a key of :data:`DOWNLOADS`) of a stored fold, made in memory.

    Parameters
    ----------
    result
        A stored fold.
    name
        ``summary.json``, ``curves.csv``, ``fold.nc`` or a figure ``<name>.png``
        (``moment``, ``energy``, ``shapes``, ``snapshots`` and ``report``, the 2x2
        summary figure).
    stem
        Start of the suggested file name (``<stem>-<name>``).
    notes
        Values the model changed, added to the JSON summary.

    Raises
    ------
    KeyError
        For an unknown ``name``.
    ValueError
        For a figure or export of an empty path (the message says so).
    """
    media_type = DOWNLOADS[name]
    if name == "summary.json":
        from ..io import summary_to_json

        from ..provenance import result_provenance

        extra = {"notes": list(notes)} if notes else {}
        extra["provenance"] = result_provenance(result, written_by="ringfold serve (the designer)")
        content = (summary_to_json(analysis.summarize(result), **extra) + "\n").encode()
    elif name == "curves.csv":
        from ..io import curves_csv

        content = curves_csv(result).encode()
    elif name == "fold.nc":
        from ..export import NETCDF_ENGINE, to_dataset

        if len(result.path) == 0:
            raise ValueError(f"the fold of {result.ring.description} has an empty path; nothing to export")
        buffer = io.BytesIO()
        dataset = to_dataset(result)
        dataset.to_netcdf(buffer, engine=NETCDF_ENGINE)
        dataset.close()
        content = buffer.getvalue()
    else:
        from .. import plotting

        makers = {"moment": plotting.plot_moment, "energy": plotting.plot_energy, "shapes": plotting.plot_shapes,
                  "snapshots": plotting.plot_snapshots, "report": plotting.plot_fold_report}
        content = _png(makers[name.removesuffix(".png")](result))
    return Download(content, media_type, f"{stem}-{name}")

