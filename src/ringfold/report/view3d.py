"""The interactive 3D view of a study report: the data behind each ``theta`` slider and its script.

Contract: :func:`interactive_view_data` turns the stored folds of one ring into plain
lists (centrelines of every model at the slider's stops, in units of ``R0``);
:data:`VIEW_SCRIPT` is the page script that draws them with plotly.js (inlined by
:mod:`ringfold.report.html`, the only module that imports plotly).
"""

from __future__ import annotations

import numpy as np

from ..plotting.study import centred_points
from ..plotting.style import MODEL_LABELS
from ..results import FoldResult, Model

__all__ = ["VIEW_FRAMES", "VIEW_SCRIPT", "interactive_view_data"]

#: Path points per fold in the interactive 3D view (the slider's stops).
VIEW_FRAMES = 49


def interactive_view_data(case_label: str, results: dict[Model, FoldResult], frames: int = VIEW_FRAMES) -> dict:
    """Data of one interactive view: centrelines of every model at ``frames`` angles.

    The slider's stops are ``frames`` angles evenly from 0 to the largest ``theta``
    reached by the first model; each model shows its stored path point nearest to the
    angle (:meth:`FoldResult.index_at`). Coordinates in units of ``R0``, centred on the
    centreline's centroid (:func:`ringfold.plotting.study.centred_points`: the models fix
    rigid translation differently), rounded to 1e-4 (0.02 mm at the default ``R0``), the
    ring closed.

    Returns
    -------
    dict
        ``{"label", "thetas", "models", "frames", "loading", "half_width"}``; ``frames[k][j]``
        is ``[x, y, z]`` (lists) of model ``j`` at stop ``k``; ``loading[k]`` the loading
        points ``A``, ``B`` of the first model.
    """
    if not results:
        raise ValueError(f"case {case_label!r} has no fold to show")
    first = next(iter(results.values()))
    thetas = np.linspace(0.0, float(np.max(first.path.theta)), frames)
    out_frames, loading = [], []
    half = 0.0
    for theta in thetas:
        row = []
        for j, result in enumerate(results.values()):
            pts = centred_points(result, result.index_at(float(theta)))
            closed = np.vstack([pts, pts[:1]])
            half = max(half, float(np.max(np.abs(closed))))
            row.append([np.round(closed[:, c], 4).tolist() for c in range(3)])
            if j == 0:
                ab = pts[[0, len(pts) // 2]]
                loading.append([np.round(ab[:, c], 4).tolist() for c in range(3)])
        out_frames.append(row)
    return {"label": case_label, "thetas": [round(float(t), 6) for t in thetas],
            "models": [MODEL_LABELS[m] for m in results], "frames": out_frames, "loading": loading,
            "half_width": round(1.08 * half, 4)}


VIEW_SCRIPT = r"""
(function () {
  "use strict";
  var styles = [{color: "#1f77b4", width: 5, dash: "solid"}, {color: "#ff7f0e", width: 4, dash: "dash"}];
  function deg(t) { return Math.round(t * 180 / Math.PI); }
  function init(view, k) {
    var div = document.getElementById("view-" + k);
    var slider = document.getElementById("slider-" + k);
    var readout = document.getElementById("theta-" + k);
    var h = view.half_width;
    var traces = view.models.map(function (name, j) {
      var f = view.frames[0][j];
      return {type: "scatter3d", mode: "lines", name: name + " model", x: f[0], y: f[1], z: f[2],
              line: styles[j % styles.length], hoverinfo: "name"};
    });
    var ab = view.loading[0];
    traces.push({type: "scatter3d", mode: "markers+text", name: "loading points", x: ab[0], y: ab[1], z: ab[2],
                 text: ["A", "B"], textposition: "top center", marker: {size: 4, color: "#d62728"},
                 hoverinfo: "text"});
    var axis = function (title) {
      return {range: [-h, h], title: {text: title}, zeroline: false, showspikes: false};
    };
    var layout = {
      margin: {l: 0, r: 0, t: 10, b: 0}, showlegend: true, legend: {x: 0, y: 1},
      scene: {xaxis: axis("E1 / R0"), yaxis: axis("E2 / R0"), zaxis: axis("E3 / R0"), aspectmode: "cube",
              camera: {eye: {x: 1.3, y: 1.3, z: 1.3}, projection: {type: "orthographic"}}},
      uirevision: "keep"
    };
    Plotly.newPlot(div, traces, layout, {displaylogo: false, responsive: true});
    function show(i) {
      var frame = view.frames[i];
      var upd = {x: [], y: [], z: []};
      frame.forEach(function (f) { upd.x.push(f[0]); upd.y.push(f[1]); upd.z.push(f[2]); });
      var ab = view.loading[i];
      upd.x.push(ab[0]); upd.y.push(ab[1]); upd.z.push(ab[2]);
      var idx = traces.map(function (_, j) { return j; });
      Plotly.restyle(div, upd, idx);
      readout.textContent = "θ = " + deg(view.thetas[i]) + "° (" + view.thetas[i].toFixed(3) + " rad)";
      div.setAttribute("data-frame", String(i));
    }
    slider.addEventListener("input", function () { show(parseInt(slider.value, 10)); });
    show(parseInt(slider.value, 10));
  }
  function start() {
    var views = JSON.parse(document.getElementById("ringfold-views").textContent);
    views.forEach(init);
    document.body.setAttribute("data-views-ready", String(views.length));
  }
  if (document.readyState === "loading") { document.addEventListener("DOMContentLoaded", start); } else { start(); }
})();
"""
