/* ringfold designer: the page's script.
 *
 * The controls hold the design as the designer sets it (ratios rc/R0 and h/t); design()
 * turns them into the API's design (mm, GPa: the names and units of `ringfold fold`).
 * A change refolds live with the rod model (debounced; a newer request aborts an older
 * one and the server drops superseded work), redraws the curves as soon as they arrive,
 * then, once the designer pauses, fetches the analysis (summary, folded shape, 3D view)
 * and the summary and shapes follow. The full-ring model runs as
 * a job with a progress bar. The stable-states panel runs the design's state catalog as
 * a job too (POST /api/stable-states; the catalog reports no progress, so its bar is
 * indeterminate), then lists the states and draws each in its own plane. The design is
 * kept in the URL's query string, so the URL restores it. Everything the page shows is also kept in window.ringfoldPage (tests and
 * benchmarks read it); no request leaves the page's own origin.
 */
(function () {
  "use strict";

  var DEBOUNCE_MS = 20;
  // the analysis (summary, folded shape, 3D view: 50-200 ms on the server) waits until the
  // designer pauses, so that during a drag the server folds only and the curves stay live
  var ANALYSIS_DELAY_MS = 120;
  var JOB_POLL_MS = 250;
  var MAX_RING_IN_URL = 6000;  // characters of the encoded ring file a share link carries
  var PI = Math.PI;

  var DEFAULTS = {
    family: "polygon", sides: 6, curvature: -1.8, size: "source", layers: 1, R0: 200, corner_ratio: 0.025,
    thickness: 0.5, aspect: 4, E: 200, nu: 0.3, model: "rod", nodes: null, perturbation: 0, contact: false
  };
  // query-string name of each control (the share link)
  var URL_NAMES = {
    family: "family", sides: "n", curvature: "c", size: "size", layers: "layers", R0: "R0",
    corner_ratio: "rc_R0", thickness: "t", aspect: "h_t", E: "E", nu: "nu", model: "model", nodes: "nodes",
    perturbation: "eps", contact: "contact"
  };

  function $(id) { return document.getElementById(id); }

  function randomId() {
    var bytes = new Uint8Array(12);
    window.crypto.getRandomValues(bytes);
    return Array.prototype.map.call(bytes, function (b) { return ("0" + b.toString(16)).slice(-2); }).join("");
  }

  var page = {
    client: randomId(), seq: 0, controls: Object.assign({}, DEFAULTS), ringFile: null, range: null,
    fold: null, analysis: null, design: null, timings: [], status: null, job: null, errors: [],
    lastInput: 0, ready: false, states: null, statesJob: null, statesDesign: null
  };
  window.ringfoldPage = page;

  // --- the design ----------------------------------------------------------------------

  function roundMm(x) { return Number(x.toPrecision(12)); }

  function design() {
    var c = page.controls;
    var d = {
      family: c.family, sides: c.sides, curvature: c.curvature, size: c.size,
      layers: c.family === "polygon" ? c.layers : 1, R0: c.R0, corner_radius: roundMm(c.corner_ratio * c.R0),
      thickness: c.thickness, height: roundMm(c.aspect * c.thickness), E: c.E, nu: c.nu
    };
    if (c.family === "chain" && page.ringFile) { d.ring_file = page.ringFile.mapping; }
    return d;
  }

  function parseValue(type, raw) {
    if (type === "int") { var i = Number(raw); return Number.isInteger(i) ? i : NaN; }
    if (type === "int-or-empty") { return raw === "" ? null : parseValue("int", raw); }
    if (type === "float") { return raw === "" ? NaN : Number(raw); }
    if (type === "bool") { return raw === true || raw === "true" || raw === "1"; }
    return String(raw);
  }

  function controlElements() { return document.querySelectorAll("[data-control]"); }

  function showControls() {
    var c = page.controls, typing = document.activeElement;
    controlElements().forEach(function (el) {
      var name = el.dataset.control, value = c[name];
      // never rewrite a box while the designer types in it ("-1." would lose its point)
      if (el === typing && (el.type === "number" || el.type === "text")) { return; }
      if (el.type === "radio") { el.checked = el.value === value; }
      else if (el.type === "checkbox") { el.checked = !!value; }
      else if (value === null || value === undefined || (typeof value === "number" && isNaN(value))) {
        if (el.type !== "range") { el.value = ""; }
      } else { el.value = String(value); }
    });
    var d = design();
    $("corner-radius-mm").textContent = "rc = " + fmt(d.corner_radius, 4) + " mm";
    $("height-mm").textContent = "h = " + fmt(d.height, 4) + " mm";
    $("nu-value").textContent = fmt(c.nu, 3);
    var family = c.family;
    document.querySelectorAll(".only-polygon").forEach(function (el) { el.hidden = family !== "polygon"; });
    document.querySelectorAll(".only-chain").forEach(function (el) { el.hidden = family !== "chain"; });
    document.querySelectorAll(".not-chain").forEach(function (el) { el.hidden = family === "chain"; });
    document.querySelectorAll(".only-der").forEach(function (el) { el.hidden = c.model !== "der"; });
    $("run-job").textContent = c.model === "der" ? "Run full-ring job" : "Run as job";
  }

  // --- the share link --------------------------------------------------------------------

  function base64url(text) {
    var bytes = new TextEncoder().encode(text), binary = "";
    bytes.forEach(function (b) { binary += String.fromCharCode(b); });
    return btoa(binary).replace(/\+/g, "-").replace(/\//g, "_").replace(/=+$/, "");
  }

  function fromBase64url(text) {
    var binary = atob(text.replace(/-/g, "+").replace(/_/g, "/"));
    var bytes = Uint8Array.from(binary, function (ch) { return ch.charCodeAt(0); });
    return new TextDecoder("utf-8", {fatal: true}).decode(bytes);
  }

  function updateUrl() {
    var c = page.controls, params = new URLSearchParams();
    Object.keys(URL_NAMES).forEach(function (name) {
      var value = c[name];
      if (value === null || value === undefined || value === DEFAULTS[name]) { return; }
      params.set(URL_NAMES[name], String(value));
    });
    var note = "";
    if (c.family === "chain" && page.ringFile) {
      var encoded = base64url(JSON.stringify(page.ringFile.mapping));
      if (encoded.length <= MAX_RING_IN_URL) { params.set("ring", encoded); }
      else { note = " (the ring file is too large for a link: share the file with it)"; }
    }
    var query = params.toString();
    history.replaceState(null, "", location.pathname + (query ? "?" + query : ""));
    $("share-url").value = location.href;
    $("share-url").title = note;
  }

  function restoreFromUrl() {
    var params = new URLSearchParams(location.search), ignored = [];
    Object.keys(URL_NAMES).forEach(function (name) {
      var raw = params.get(URL_NAMES[name]);
      if (raw === null) { return; }
      var el = document.querySelector('[data-control="' + name + '"]');
      var type = el && el.dataset.type ? el.dataset.type : (typeof DEFAULTS[name] === "number" ? "float" : "string");
      var value = parseValue(type, raw);
      if (typeof value === "number" && !isFinite(value)) { ignored.push(URL_NAMES[name] + "=" + raw); return; }
      page.controls[name] = value;
    });
    var ring = params.get("ring");
    if (ring) {
      try {
        var text = fromBase64url(ring);
        return uploadRingText(text, "ring file from the link").then(function () { return ignored; });
      } catch (err) { ignored.push("ring (not a ring file)"); }
    }
    return Promise.resolve(ignored);
  }

  // --- messages -------------------------------------------------------------------------

  function fmt(x, digits) {
    if (x === null || x === undefined || !isFinite(x)) { return "—"; }
    return Number(x).toPrecision(digits || 5).replace(/(\.\d*?)0+(e|$)/, "$1$2").replace(/\.(e|$)/, "$1");
  }

  function showError(text, hint) {
    var box = $("message");
    box.textContent = text;
    if (hint) {
      var span = document.createElement("span");
      span.className = "hint";
      span.textContent = hint === "full ring" ? "Choose the full-ring model (a job) for this ring."
        : hint === "run it as a job" ? "Too slow for a live refold: press “Run as job”." : hint;
      box.appendChild(span);
    }
    box.hidden = false;
    box.dataset.kind = "error";
    $("results").classList.add("stale");
  }

  function clearError() {
    $("message").hidden = true;
    $("message").textContent = "";
    $("results").classList.remove("stale");
  }

  async function readJson(response) {
    try { return await response.json(); }
    catch (err) { return {error: "the server answered " + response.status + " without JSON"}; }
  }

  // --- the curvature slider's ends ----------------------------------------------------------

  async function updateRange() {
    var c = page.controls;
    if (c.family !== "polygon" || !Number.isInteger(c.sides) || c.sides < 3) { return; }
    var response = await fetch("/api/range?sides=" + c.sides + "&size=" + encodeURIComponent(c.size));
    var body = await readJson(response);
    if (!response.ok) { showError(body.error); return; }
    page.range = body;
    var slider = $("curvature");
    slider.min = String(body.slider_low);
    slider.max = String(body.slider_high);
    slider.step = String(body.step);
    $("curvature-value").min = String(body.slider_low);
    $("curvature-value").max = String(body.slider_high);
    $("curvature-low").textContent = fmt(body.slider_low, 5);
    $("curvature-high").textContent = fmt(body.slider_high, 5);
    $("curvature-low").title = "admissible range [" + body.low + ", " + body.high + "]";
  }

  // --- live refolds ---------------------------------------------------------------------------

  var refoldTimer = null, analysisTimer = null, pendingFold = null, pendingAnalysis = null;

  function designChanged(t0) {
    page.lastInput = t0;
    if (analysisTimer !== null) { clearTimeout(analysisTimer); analysisTimer = null; }
    showControls();
    updateUrl();
    markStatesStale();
    if (page.controls.model !== "rod") {
      $("footer-status").textContent = "design changed: press “Run full-ring job” to fold it with the full-ring model";
      return;
    }
    if (refoldTimer !== null) { clearTimeout(refoldTimer); }
    refoldTimer = setTimeout(function () { refoldTimer = null; refold(t0); }, DEBOUNCE_MS);
  }

  async function refold(t0) {
    if (page.controls.family === "chain" && !page.ringFile) {
      showError("upload a ring file (JSON) to fold it");
      return;
    }
    var seq = ++page.seq;
    if (pendingFold) { pendingFold.abort(); }
    if (pendingAnalysis) { pendingAnalysis.abort(); }
    var controller = new AbortController();
    pendingFold = controller;
    var d = design();
    var response, body, sent = performance.now(), received;
    try {
      response = await fetch("/api/fold", {
        method: "POST", headers: {"Content-Type": "application/json"}, signal: controller.signal,
        body: JSON.stringify({design: d, client: page.client, seq: seq})
      });
      body = await readJson(response);
      received = performance.now();
    } catch (err) {
      if (err.name === "AbortError") { return; }
      showError("the server did not answer (" + err.message + "); is `ringfold serve` still running?");
      return;
    }
    if (seq !== page.seq) { return; }  // a newer request is on its way
    pendingFold = null;
    if (response.status === 409) { return; }
    if (!response.ok) { showError(body.error || ("HTTP " + response.status), body.hint); return; }
    clearError();
    page.design = d;
    page.fold = body;
    await drawCurves(body);
    // slider change to redrawn curves, and its parts: the debounce, the round trip, the drawing
    var drawn = performance.now();
    page.timings.push({seq: seq, ms: drawn - t0, wait_ms: sent - t0, request_ms: received - sent,
                       draw_ms: drawn - received, cached: body.cached, key: body.key});
    document.body.dataset.foldKey = body.key;
    document.body.dataset.foldSeq = String(seq);
    enableDownloads(body.key);
    $("footer-status").textContent = (body.cached ? "from the cache" : "folded in " + fmt(1000 * body.wall_seconds, 3)
      + " ms") + " · " + body.description;
    analysisTimer = setTimeout(function () { analysisTimer = null; loadAnalysis(body.key, seq, true); },
                               ANALYSIS_DELAY_MS);
  }

  async function loadAnalysis(key, seq, supersedable) {
    if (pendingAnalysis) { pendingAnalysis.abort(); }
    var controller = new AbortController();
    pendingAnalysis = controller;
    var url = "/api/results/" + key + "/analysis" + (supersedable ? "?client=" + page.client + "&seq=" + seq : "");
    var response, body;
    try {
      response = await fetch(url, {signal: controller.signal});
      body = await readJson(response);
    } catch (err) {
      if (err.name === "AbortError") { return; }
      showError("the server did not answer (" + err.message + ")");
      return;
    }
    if (seq !== page.seq || response.status === 409) { return; }
    pendingAnalysis = null;
    if (!response.ok) { showError(body.error || ("HTTP " + response.status)); return; }
    page.analysis = body;
    drawSummary(body.summary);
    drawShape(body);
    draw3d(body.view);
    document.body.dataset.analysisKey = key;
  }

  // --- drawing ---------------------------------------------------------------------------------

  var PLOT_CONFIG = {displaylogo: false, responsive: true, modeBarButtonsToRemove: ["sendDataToCloud"]};

  function angleAxis() {
    return {title: {text: "θ (rad)"}, range: [0, PI], tickvals: [0, PI / 4, PI / 2, 3 * PI / 4, PI],
            ticktext: ["0", "π/4", "π/2", "3π/4", "π"], zeroline: false};
  }

  function curveTraces(body, column, name) {
    var curves = body.curves, snap = body.snapping_point;
    var traces = [{x: curves.theta, y: curves[column], mode: "lines", name: name, line: {color: "#1f77b4", width: 2},
                   hovertemplate: "θ = %{x:.4f}<br>" + name + " = %{y:.5g}<extra></extra>"}];
    if (snap && snap.interior) {
      traces.push({x: [snap.theta], y: [snap[column]], mode: "markers", name: "snapping point",
                   marker: {symbol: "triangle-down", size: 12, color: "#d62728", line: {color: "#000", width: 1}},
                   hovertemplate: "snapping point<br>θ = %{x:.4f}<br>" + name + " = %{y:.5g}<extra></extra>"});
    }
    return traces;
  }

  function curveLayout(title, ytitle) {
    return {title: {text: title, font: {size: 14}}, margin: {l: 60, r: 15, t: 36, b: 45}, xaxis: angleAxis(),
            yaxis: {title: {text: ytitle}}, showlegend: true, legend: {x: 0.01, y: 0.99}, uirevision: "curves"};
  }

  function drawCurves(body) {
    var title = body.status === "completed" ? "" : " (path stopped: " + body.stop_reason + ")";
    return Promise.all([
      Plotly.react("moment-plot", curveTraces(body, "moment_bar", "M̄"),
                   curveLayout("moment at a loading point" + title, "M̄ = M R0 / GJ"), PLOT_CONFIG),
      Plotly.react("energy-plot", curveTraces(body, "energy_bar", "Ū"),
                   curveLayout("strain energy of the ring" + title, "Ū = U R0 / GJ"), PLOT_CONFIG)
    ]);
  }

  function drawShape(analysis) {
    var s = analysis.summary, traces = [];
    if (analysis.deployed) {
      traces.push({x: analysis.deployed.u, y: analysis.deployed.v, mode: "lines", name: "deployed (θ = 0)",
                   line: {color: "#bbb", width: 1, dash: "dot"}, hoverinfo: "skip"});
    }
    if (analysis.folded) {
      traces.push({x: analysis.folded.u, y: analysis.folded.v, mode: "lines", name: "folded (θ = " +
                   fmt(analysis.folded.theta * 180 / PI, 4) + "°)", line: {color: "#1f77b4", width: 2},
                   hoverinfo: "skip"});
    }
    var title = s.packing_ratio === null
      ? "folded shape: " + (s.null_reasons.packing_ratio || "no folded state")
      : (s.loops + " loop" + (s.loops === 1 ? "" : "s") + " · packing ratio " + fmt(100 * s.packing_ratio, 4) + " %");
    if (title.length > 90) { title = title.slice(0, 87) + "…"; }
    $("shape-plot").dataset.packingRatio = String(s.packing_ratio);
    $("shape-plot").dataset.loops = String(s.loops);
    return Plotly.react("shape-plot", traces, {
      title: {text: title, font: {size: 13}}, margin: {l: 45, r: 15, t: 36, b: 40}, showlegend: true,
      legend: {x: 0.01, y: 0.01, bgcolor: "rgba(255,255,255,0.7)"},
      xaxis: {title: {text: "in its plane / R0"}, zeroline: false},
      yaxis: {scaleanchor: "x", scaleratio: 1, zeroline: false}, uirevision: "shape"
    }, PLOT_CONFIG);
  }

  var view = null;

  function draw3d(data) {
    view = data;
    var slider = $("theta-slider");
    if (!data) { Plotly.purge("view-plot"); slider.disabled = true; return; }
    slider.disabled = false;
    var last = data.frames.length - 1;
    var keep = slider.dataset.touched === "true" && Number(slider.value) <= last;
    slider.max = String(last);
    if (!keep) { slider.value = String(last); }
    var h = data.half_width, i = Number(slider.value), f = data.frames[i][0], ab = data.loading[i];
    var axis = function (title) { return {range: [-h, h], title: {text: title}, zeroline: false}; };
    var traces = [
      {type: "scatter3d", mode: "lines", name: "centreline", x: f[0], y: f[1], z: f[2],
       line: {color: "#1f77b4", width: 5}, hoverinfo: "skip"},
      {type: "scatter3d", mode: "markers+text", name: "loading points", x: ab[0], y: ab[1], z: ab[2],
       text: ["A", "B"], textposition: "top center", marker: {size: 4, color: "#d62728"}, hoverinfo: "text"}
    ];
    return Plotly.react("view-plot", traces, {
      margin: {l: 0, r: 0, t: 10, b: 0}, showlegend: false, uirevision: "view",
      scene: {xaxis: axis("E1 / R0"), yaxis: axis("E2 / R0"), zaxis: axis("E3 / R0"), aspectmode: "cube",
              camera: {eye: {x: 1.3, y: 1.3, z: 1.3}, projection: {type: "orthographic"}}}
    }, PLOT_CONFIG).then(function () { showTheta(i); });
  }

  function showTheta(i) {
    if (!view) { return; }
    var f = view.frames[i][0], ab = view.loading[i];
    Plotly.restyle("view-plot", {x: [f[0], ab[0]], y: [f[1], ab[1]], z: [f[2], ab[2]]}, [0, 1]);
    var theta = view.thetas[i];
    $("theta-value").textContent = "θ = " + Math.round(theta * 180 / PI) + "° (" + theta.toFixed(3) + " rad)";
    $("view-plot").dataset.frame = String(i);
  }

  function item(label, valueText, cls, reason, field, raw) {
    var div = document.createElement("div");
    div.className = "item";
    var l = document.createElement("div"), v = document.createElement("div");
    l.className = "label"; l.textContent = label;
    v.className = "value" + (cls ? " " + cls : ""); v.textContent = valueText;
    if (field) { v.dataset.field = field; v.dataset.value = JSON.stringify(raw === undefined ? null : raw); }
    div.appendChild(l); div.appendChild(v);
    if (reason) {
      var r = document.createElement("span");
      r.className = "reason"; r.textContent = reason;
      div.appendChild(r);
    }
    return div;
  }

  function yesNo(x) { return x === null || x === undefined ? "—" : (x ? "yes" : "no"); }

  function drawSummary(s) {
    var box = $("summary"), why = s.null_reasons || {};
    box.textContent = "";
    box.appendChild(item("classification", s.state, "state-" + s.state, why.state, "state", s.state));
    box.appendChild(item("bistable", yesNo(s.bistable), "", why.bistable, "bistable", s.bistable));
    box.appendChild(item("snapping point M̄", fmt(s.peak_moment, 5) + (s.theta_at_peak === null ? "" :
      " at θ = " + fmt(s.theta_at_peak, 4) + " rad"), "", why.peak_moment, "peak_moment", s.peak_moment));
    box.appendChild(item("Ū(π)", fmt(s.energy_at_pi, 5) + " (force-free " + fmt(s.energy_at_pi_force_free, 5) + ")",
      "", why.energy_at_pi, "energy_at_pi", s.energy_at_pi));
    box.appendChild(item("packing ratio", s.packing_ratio === null ? "—" : fmt(100 * s.packing_ratio, 4) + " %", "",
      why.packing_ratio, "packing_ratio", s.packing_ratio));
    box.appendChild(item("loops", s.loops === null ? "—" : String(s.loops), "", why.loops, "loops", s.loops));
    box.appendChild(item("straight sides · self-contact", yesNo(s.straight_sides) + " · " + yesNo(s.self_intersecting),
      "", why.straight_sides || why.self_intersecting, "straight_sides", s.straight_sides));
    box.appendChild(item("saddle energy Ū", fmt(s.saddle_energy, 5), "", why.saddle_energy, "saddle_energy",
      s.saddle_energy));
    box.appendChild(item("barrier to fold · to unfold ΔŪ", fmt(s.barrier_to_fold, 5) + " · " +
      fmt(s.barrier_to_unfold, 5), "", why.barrier_to_fold || why.barrier_to_unfold, "barrier_to_unfold",
      s.barrier_to_unfold));
    var status = s.status === "completed" ? "completed" : "failed: " + s.stop_reason;
    box.appendChild(item("path", status + " · " + s.path_points + " points", s.status === "completed" ? "" : "failed",
      s.status === "completed" ? "" : s.message, "status", s.status));
    box.appendChild(item("model", s.extra.model_description || s.model, "", "", "model", s.model));
    box.appendChild(item("fold time", fmt(1000 * s.wall_seconds, 3) + " ms", "", "", "wall_seconds", s.wall_seconds));
    if (s.notes && s.notes.length) { box.appendChild(item("notes", s.notes.join("; "), "", "", "notes", s.notes)); }
    box.dataset.key = page.analysis ? page.analysis.key : "";
  }

  function enableDownloads(key) {
    document.querySelectorAll("#downloads a").forEach(function (a) {
      a.href = "/api/results/" + key + "/files/" + a.dataset.file;
      a.setAttribute("download", "");
      a.setAttribute("aria-disabled", "false");
    });
  }

  // --- ring files --------------------------------------------------------------------------------

  async function uploadRingText(content, name) {
    var response, body;
    try {
      response = await fetch("/api/ring-file", {method: "POST", headers: {"Content-Type": "application/json"},
                                                 body: content});
      body = await readJson(response);
    } catch (err) { showError("the server did not answer (" + err.message + ")"); return false; }
    if (!response.ok) {
      page.ringFile = null;
      $("ring-file-info").textContent = "";
      showError(body.error || ("HTTP " + response.status));
      return false;
    }
    page.ringFile = {mapping: body.ring_file, name: name, description: body.description, models: body.models};
    page.controls.family = "chain";
    $("ring-file-info").textContent = body.description + " · " + body.pieces + " pieces · " +
      (body.models.indexOf("rod") >= 0 ? "rod and full ring" : "full ring only (not symmetric)");
    clearError();
    return true;
  }

  async function uploadRingFile(file) {
    // the server checks the size (from the declared length, before reading) and everything
    // else; the page sends the file's bytes as they are, without reading them itself
    if (await uploadRingText(file, file.name)) { designChanged(performance.now()); }
  }

  // --- jobs ------------------------------------------------------------------------------------------

  var jobTimer = null;

  function showJob(job) {
    page.job = job;
    $("job-progress").value = job.progress;
    var text = job.state;
    if (job.state === "queued") { text = "waiting (place " + job.position + ")"; }
    if (job.state === "running") { text = "running " + Math.round(100 * job.progress) + " %"; }
    if (job.state === "done") { text = "done in " + fmt(job.elapsed_seconds, 3) + " s"; }
    if (job.state === "failed") { text = "failed: " + job.message; }
    $("job-status").textContent = text;
    $("job-status").dataset.state = job.state;
    $("cancel-job").disabled = job.state !== "queued" && job.state !== "running";
  }

  async function runJob() {
    var c = page.controls, model = c.model === "der" ? "der" : "rod";
    var request = {design: design(), model: model};
    if (model === "der") {
      request.nodes = c.nodes; request.perturbation = c.perturbation; request.contact = !!c.contact;
    }
    var response = await fetch("/api/jobs", {method: "POST", headers: {"Content-Type": "application/json"},
                                              body: JSON.stringify(request)});
    var body = await readJson(response);
    if (!response.ok) { showError(body.error || ("HTTP " + response.status), body.hint); return; }
    clearError();
    page.jobDesign = request.design;
    showJob(body);
    pollJob(body.id);
  }

  function pollJob(id) {
    if (jobTimer !== null) { clearTimeout(jobTimer); jobTimer = null; }
    var job = page.job;
    if (job && job.id === id && job.state === "done") { jobFinished(job); return; }
    if (job && job.id === id && (job.state === "failed" || job.state === "cancelled")) { return; }
    jobTimer = setTimeout(async function () {
      var response = await fetch("/api/jobs/" + encodeURIComponent(id));
      var body = await readJson(response);
      if (!response.ok) { showError(body.error); return; }
      if (!page.job || page.job.id !== id) { return; }
      showJob(body);
      pollJob(id);
    }, JOB_POLL_MS);
  }

  async function jobFinished(job) {
    var response = await fetch("/api/results/" + job.key);
    var body = await readJson(response);
    if (!response.ok) { showError(body.error); return; }
    var seq = ++page.seq;  // the job's result replaces what the live refolds showed
    if (pendingFold) { pendingFold.abort(); }
    page.design = page.jobDesign;
    page.fold = body;
    clearError();
    await drawCurves(body);
    document.body.dataset.foldKey = body.key;
    enableDownloads(body.key);
    $("footer-status").textContent = "job folded in " + fmt(body.wall_seconds, 3) + " s · " + body.description;
    loadAnalysis(body.key, seq, false);
  }

  async function cancelJob() {
    if (!page.job) { return; }
    var response = await fetch("/api/jobs/" + encodeURIComponent(page.job.id), {method: "DELETE"});
    var body = await readJson(response);
    if (!response.ok) { showError(body.error); return; }
    showJob(body);
  }

  // --- status, stable states --------------------------------------------------------------------------

  async function pollStatus() {
    var response, body;
    try { response = await fetch("/api/status"); body = await readJson(response); }
    catch (err) { setTimeout(pollStatus, 1000); return; }
    page.status = body;
    $("version").textContent = "ringfold " + body.version;
    var badge = $("kernel-status");
    $("contact-row").hidden = !body.features.contact;
    showStatesButtons();
    $("stable-states").setAttribute("aria-disabled", String(!body.features.stable_states));
    if (!body.features.stable_states) {
      $("stable-states-status").textContent = body.features.states_catalog ? "not offered by this server"
        : "not installed (ringfold.states)";
    }
    if (body.warm) {
      badge.textContent = body.warm_error ? "kernels failed to load: " + body.warm_error
        : "kernels warm (" + fmt(body.warm_seconds, 2) + " s at start): a rod refold takes about 40 ms";
      badge.dataset.warm = "true";
    } else {
      badge.textContent = "warming up the numerical kernels (the first fold waits for them)…";
      setTimeout(pollStatus, 500);
    }
  }

  // --- stable states ----------------------------------------------------------------------------------

  var statesTimer = null;

  function statesRunning() {
    var job = page.statesJob;
    return !!job && (job.state === "queued" || job.state === "running");
  }

  function showStatesButtons() {
    var offered = !!(page.status && page.status.features.stable_states);
    $("stable-states-button").disabled = !offered || statesRunning();
    $("stable-states-cancel").disabled = !statesRunning();
  }

  function showStatesError(text) {
    var box = $("stable-states-error");
    box.textContent = text;
    box.hidden = !text;
  }

  function showStatesJob(job) {
    page.statesJob = job;
    var bar = $("stable-states-progress"), text = job.state;
    // a running catalog reports no fraction (null): the bar is indeterminate
    if (job.progress === null) { bar.removeAttribute("value"); } else { bar.value = job.progress; }
    if (job.state === "queued") { text = "waiting (place " + job.position + ")"; }
    if (job.state === "running") {
      text = "searching… " + fmt(job.elapsed_seconds || 0, 2) + " s (a catalog takes about 5–20 s)";
    }
    if (job.state === "done") { text = "done: " + job.message; }
    if (job.state === "failed") { text = "failed"; }
    $("stable-states-status").textContent = text;
    $("stable-states-status").dataset.state = job.state;
    if (job.state === "failed") { showStatesError("the stable-state search failed: " + job.message); }
    showStatesButtons();
  }

  async function findStableStates() {
    if (page.controls.family === "chain" && !page.ringFile) {
      showStatesError("upload a ring file (JSON) to search its states");
      return;
    }
    var request = {design: design()};
    var response, body;
    $("stable-states-button").disabled = true;
    try {
      response = await fetch("/api/stable-states", {method: "POST", headers: {"Content-Type": "application/json"},
                                                    body: JSON.stringify(request)});
      body = await readJson(response);
    } catch (err) {
      showStatesError("the server did not answer (" + err.message + "); is `ringfold serve` still running?");
      showStatesButtons();
      return;
    }
    if (!response.ok) {
      showStatesError(body.error || ("HTTP " + response.status));
      showStatesButtons();
      return;
    }
    showStatesError("");
    page.statesRequestDesign = request.design;
    showStatesJob(body);
    pollStatesJob(body.id);
  }

  function pollStatesJob(id) {
    if (statesTimer !== null) { clearTimeout(statesTimer); statesTimer = null; }
    var job = page.statesJob;
    if (!job || job.id !== id) { return; }
    if (job.state === "done") { loadStates(job); return; }
    if (job.state === "failed" || job.state === "cancelled") { return; }
    statesTimer = setTimeout(async function () {
      statesTimer = null;
      var response, body;
      try {
        response = await fetch("/api/jobs/" + encodeURIComponent(id));
        body = await readJson(response);
      } catch (err) {
        showStatesError("the server did not answer (" + err.message + ")");
        return;
      }
      if (!page.statesJob || page.statesJob.id !== id) { return; }
      if (!response.ok) {
        showStatesError(body.error || ("HTTP " + response.status));
        page.statesJob = null;
        showStatesButtons();
        return;
      }
      showStatesJob(body);
      pollStatesJob(id);
    }, JOB_POLL_MS);
  }

  async function cancelStates() {
    var job = page.statesJob;
    if (!job) { return; }
    var response, body;
    try {
      response = await fetch("/api/jobs/" + encodeURIComponent(job.id), {method: "DELETE"});
      body = await readJson(response);
    } catch (err) { showStatesError("the server did not answer (" + err.message + ")"); return; }
    if (!response.ok) { showStatesError(body.error || ("HTTP " + response.status)); return; }
    showStatesJob(body);
  }

  async function loadStates(job) {
    var response, body;
    try {
      response = await fetch(job.result);
      body = await readJson(response);
    } catch (err) { showStatesError("the server did not answer (" + err.message + ")"); return; }
    if (!page.statesJob || page.statesJob.id !== job.id) { return; }
    if (!response.ok) { showStatesError(body.error || ("HTTP " + response.status)); return; }
    page.states = body;
    page.statesDesign = page.statesRequestDesign;
    showStatesError("");
    await drawStates(body);
    markStatesStale();
    document.getElementById("stable-states").dataset.key = body.key;
  }

  function shapeText(st) {
    return st.loops === null ? "non-planar" : st.loops + " loop" + (st.loops === 1 ? "" : "s");
  }

  function lowestEigenvalue(st) {
    return st.lowest_eigenvalues && st.lowest_eigenvalues.length ? st.lowest_eigenvalues[0] : null;
  }

  var STATE_DASH = {stable: "solid", unstable: "dash", undecided: "dot"};
  var STATE_COLOUR = {stable: "#2a7d2a", unstable: "#b00020", undecided: "#a66a00"};

  function cell(row, text, cls, title) {
    var td = document.createElement("td");
    td.textContent = text;
    if (cls) { td.className = cls; }
    if (title) { td.title = title; }
    row.appendChild(td);
    return td;
  }

  function drawStates(catalog) {
    var tbody = $("stable-states-table").querySelector("tbody"), plots = $("stable-states-plots");
    tbody.textContent = "";
    plots.querySelectorAll(".state-plot").forEach(function (div) { Plotly.purge(div); });
    plots.textContent = "";
    var notes = $("stable-states-notes");
    notes.textContent = "";
    catalog.notes.forEach(function (note) {
      var li = document.createElement("li");
      li.textContent = note;
      notes.appendChild(li);
    });
    // one scale for every state (in R0), so that their sizes compare at a glance
    var reach = 0;
    catalog.states.forEach(function (st) {
      st.outline.forEach(function (p) { reach = Math.max(reach, Math.abs(p[0]), Math.abs(p[1])); });
    });
    var range = [-1.08 * (reach || 1), 1.08 * (reach || 1)];
    var drawn = [];
    catalog.states.forEach(function (st) {
      var why = st.null_reasons || {};
      var row = document.createElement("tr");
      row.className = "state-row " + st.stability;
      row.dataset.index = String(st.index);
      row.dataset.stability = st.stability;
      row.dataset.energy = JSON.stringify(st.energy_bar);
      cell(row, String(st.index));
      cell(row, shapeText(st), "", why.loops);
      cell(row, st.stability, "stability-" + st.stability, st.stability_basis);
      cell(row, fmt(st.energy_bar, 6), "number");
      var eig = lowestEigenvalue(st);
      cell(row, eig === null ? "—" : fmt(eig, 4), "number", why.lowest_eigenvalues);
      cell(row, Object.keys(st.energies_by_model).join(" + "), "", st.found_by.join("\n"));
      tbody.appendChild(row);

      var div = document.createElement("div");
      div.className = "state-plot";
      div.dataset.index = String(st.index);
      div.dataset.stability = st.stability;
      plots.appendChild(div);
      var u = st.outline.map(function (p) { return p[0]; }), v = st.outline.map(function (p) { return p[1]; });
      drawn.push(Plotly.newPlot(div, [{
        x: u, y: v, mode: "lines", hoverinfo: "skip", name: shapeText(st),
        line: {color: STATE_COLOUR[st.stability] || "#1f77b4", width: 2, dash: STATE_DASH[st.stability] || "solid"}
      }], {
        title: {text: "#" + st.index + " · " + shapeText(st) + " · " + st.stability + "<br>Ū = " + fmt(st.energy_bar, 5),
                font: {size: 11}},
        margin: {l: 28, r: 8, t: 38, b: 22}, showlegend: false,
        xaxis: {range: range, zeroline: false, tickfont: {size: 9}},
        yaxis: {range: range, scaleanchor: "x", scaleratio: 1, zeroline: false, tickfont: {size: 9}}
      }, {displayModeBar: false, staticPlot: true, responsive: true}));
    });
    $("stable-states-table").hidden = catalog.states.length === 0;
    var stable = catalog.stable.length;
    $("stable-states-summary").textContent = catalog.ring + ": " + catalog.states.length + " state" +
      (catalog.states.length === 1 ? "" : "s") + ", " + stable + " stable (searched by " + catalog.models.join(" + ") +
      " in " + fmt(catalog.seconds, 3) + " s)" + (catalog.states.length ? "" : ": no state found");
    return Promise.all(drawn);
  }

  function markStatesStale() {
    var panel = $("stable-states"), stale = !!page.states && !!page.statesDesign &&
      JSON.stringify(page.statesDesign) !== JSON.stringify(design());
    panel.classList.toggle("stale", stale);
    panel.dataset.stale = String(stale);
    $("stable-states-stale").hidden = !stale;
  }

  // --- wiring ------------------------------------------------------------------------------------------

  function onControl(event) {
    var el = event.target, name = el.dataset.control;
    if (!name) { return; }
    var t0 = performance.now();
    var raw = el.type === "checkbox" ? el.checked : el.value;
    var value = parseValue(el.dataset.type || "string", raw);
    if (el.type === "radio" && !el.checked) { return; }
    page.controls[name] = value;
    if (name === "sides" || name === "size" || name === "family") {
      updateRange().then(function () { clampCurvature(); designChanged(t0); });
      return;
    }
    designChanged(t0);
  }

  function clampCurvature() {
    var r = page.range, c = page.controls;
    if (!r || c.family !== "polygon" || !isFinite(c.curvature)) { return; }
    if (c.curvature < r.slider_low) { c.curvature = r.slider_low; }
    if (c.curvature > r.slider_high) { c.curvature = r.slider_high; }
  }

  function start() {
    var form = $("design-form");
    form.addEventListener("submit", function (event) { event.preventDefault(); });
    form.addEventListener("input", onControl);
    form.addEventListener("change", function (event) {
      if (event.target.type === "radio" || event.target.tagName === "SELECT" || event.target.type === "checkbox") {
        onControl(event);
      }
    });
    $("ring-file").addEventListener("change", function () {
      var file = $("ring-file").files[0];
      if (file) { uploadRingFile(file); }
    });
    $("run-job").addEventListener("click", runJob);
    $("cancel-job").addEventListener("click", cancelJob);
    $("copy-link").addEventListener("click", function () {
      var input = $("share-url");
      if (navigator.clipboard && window.isSecureContext) {
        navigator.clipboard.writeText(input.value).catch(function () { input.select(); });
      } else { input.select(); }
    });
    $("theta-slider").addEventListener("input", function () {
      $("theta-slider").dataset.touched = "true";
      showTheta(Number($("theta-slider").value));
    });
    $("stable-states-button").addEventListener("click", findStableStates);
    $("stable-states-cancel").addEventListener("click", cancelStates);
    pollStatus();
    restoreFromUrl().then(function (ignored) {
      showControls();
      return updateRange().then(function () {
        showControls();
        if (ignored.length) { showError("ignored link values: " + ignored.join(", ")); }
        page.ready = true;
        document.body.dataset.ready = "true";
        designChanged(performance.now());
      });
    });
  }

  if (document.readyState === "loading") { document.addEventListener("DOMContentLoaded", start); } else { start(); }
})();
