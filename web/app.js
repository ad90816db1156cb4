// rheosweep dashboard: a hash-routed single page over the JSON API (DESIGN.md §5).
// No build step: plain browser JavaScript plus the vendored Chart.js UMD bundle.
"use strict";

const REGIME_COLOURS = { tank_treading: "#1f77b4", tumbling: "#d62728", mixed: "#9467bd", undetermined: "#888888", none: "#333333" };
const Y_LABELS = { eta: "η (intrinsic viscosity)", eta_star: "η*/η0", theta_mean: "θ (degrees)", free_layer: "δ/R0", tumbling_fraction: "tumbling fraction" };
const STATES = ["queued", "running", "succeeded", "failed", "cancelled"];
// Base parameters offered as form fields (the rest go in "more parameters").
const FORM_KEYS = [
  ["n_vesicles", "number of vesicles N", "1"], ["lambda", "viscosity contrast Λ", "1"], ["ca", "capillary number Ca", "10"],
  ["swelling", "swelling degree Δ", "0.8"], ["re", "Reynolds number Re", "0.5"], ["confinement", "confinement χ", "0.2"],
  ["r0", "resolution R0 (lattice units)", ""], ["strain_skip", "window start γt", "62.5"], ["strain_end", "window end γt", "208.33"],
  ["collision", "collision (trt, bgk)", "trt"], ["stop", "stop (fixed, converged)", "fixed"], ["seed", "seed", "1"],
];
const AXIS_KEYS = ["lambda", "n_vesicles", "phi", "ca", "swelling", "re", "confinement", "r0", "tau_out", "seed", "collision", "kernel", "precision"];

let timer = null;
let charts = [];
window.rheosweep = { charts };

function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === "class") e.className = v;
    else if (k.startsWith("on")) e.addEventListener(k.slice(2), v);
    else if (v !== undefined && v !== null && v !== false) e.setAttribute(k, v === true ? "" : v);
  }
  for (const c of children.flat()) e.append(c instanceof Node ? c : document.createTextNode(String(c)));
  return e;
}

function token() { return localStorage.getItem("rheosweep.token") || ""; }

async function api(path, opts = {}) {
  const headers = Object.assign({}, opts.headers || {});
  if (opts.body !== undefined) headers["content-type"] = "application/json";
  if (token()) headers["authorization"] = "Bearer " + token();
  const resp = await fetch(path, { method: opts.method || "GET", headers, body: opts.body === undefined ? undefined : JSON.stringify(opts.body) });
  const text = await resp.text();
  let data = null;
  try { data = text ? JSON.parse(text) : null; } catch (_) { data = text; }
  if (!resp.ok) {
    const err = new Error((data && data.message) || resp.statusText);
    err.status = resp.status; err.body = data;
    throw err;
  }
  return data;
}

function fmt(v, digits = 4) {
  if (v === null || v === undefined) return "—";
  if (typeof v === "number") return Math.abs(v) >= 1e4 || (Math.abs(v) < 1e-3 && v !== 0) ? v.toExponential(3) : +v.toPrecision(digits) + "";
  return String(v);
}

function chips(counts) {
  return el("span", {}, STATES.filter(s => counts[s] > 0).map(s => el("span", { class: "chip " + s }, `${counts[s]} ${s}`)));
}

function bar(p) { return el("div", { class: "bar", title: (100 * p).toFixed(1) + " %" }, el("span", { style: `width:${(100 * p).toFixed(1)}%` })); }

function clearView() {
  if (timer) { clearInterval(timer); timer = null; }
  charts.forEach(c => c.destroy());
  charts.length = 0;
  const v = document.getElementById("view");
  v.replaceChildren();
  return v;
}

function every(ms, f) { f(); timer = setInterval(f, ms); }

function showError(where, e) {
  where.replaceChildren(el("div", { class: "errorbox" }, e.status === 401 ? "The server needs an API token (enter it at the top right)." : `Error: ${e.message}`));
}

// ---------------------------------------------------------------- sweeps list + form
function sweepsView() {
  const v = clearView();
  const list = el("div", { class: "card" }, el("h1", {}, "Sweeps"), el("div", { id: "sweeps" }, "loading…"));
  v.append(list, submitForm());
  every(2000, async () => {
    try {
      const data = await api("/api/sweeps?limit=100");
      const box = document.getElementById("sweeps");
      if (!box) return;
      if (data.sweeps.length === 0) { box.replaceChildren(el("p", { class: "note" }, "No sweeps yet: submit one below.")); return; }
      const rows = data.sweeps.map(s => {
        const active = s.counts.queued + s.counts.running > 0;
        return el("tr", {},
          el("td", {}, el("a", { href: `#/sweep/${s.id}` }, s.name || "(unnamed)")),
          el("td", { class: "note" }, new Date(s.created_at).toLocaleString()),
          el("td", {}, chips(s.counts)),
          el("td", {}, bar(s.progress)),
          el("td", {}, active ? el("button", { class: "danger", onclick: async ev => { ev.target.disabled = true; try { await api(`/api/sweeps/${s.id}/cancel`, { method: "POST", body: {} }); } catch (e) { alert(e.message); } } }, "cancel") : ""));
      });
      box.replaceChildren(el("table", {}, el("thead", {}, el("tr", {}, ["name", "created", "jobs", "progress", ""].map(h => el("th", {}, h)))), el("tbody", {}, rows)),
        el("p", { class: "note" }, `${data.total} sweep(s)`));
    } catch (e) { const box = document.getElementById("sweeps"); if (box) showError(box, e); }
  });
}

function field(name, label, placeholder, input) {
  return el("div", { class: "field", "data-field": name }, el("label", { for: "f-" + name }, label), input || el("input", { id: "f-" + name, name, placeholder }), el("div", { class: "msg" }));
}

function axisRow(key = "lambda", values = "1, 2, 4, 8, 16") {
  const sel = el("select", {}, AXIS_KEYS.map(k => el("option", { value: k, selected: k === key }, k)));
  const vals = el("input", { value: values, placeholder: "comma-separated values" });
  const row = el("div", { class: "axisrow" },
    el("div", { class: "field" }, el("label", {}, "axis"), sel),
    el("div", { class: "field axisvalues", "data-field": "axes." + key }, el("label", {}, "values"), vals, el("div", { class: "msg" })),
    el("button", { class: "secondary", type: "button", onclick: () => row.remove() }, "remove"));
  sel.addEventListener("change", () => row.querySelector(".axisvalues").setAttribute("data-field", "axes." + sel.value));
  return row;
}

function parseValue(s) {
  const t = s.trim();
  if (t === "") return undefined;
  const n = Number(t);
  return Number.isFinite(n) && /^[-+0-9.eE]+$/.test(t) ? n : t;
}

function readForm(form) {
  const base = {};
  for (const [k] of FORM_KEYS) {
    const v = parseValue(form.querySelector(`#f-${k}`).value);
    if (v !== undefined) base[k] = v;
  }
  const extra = form.querySelector("#f-extra").value.trim();
  if (extra) Object.assign(base, JSON.parse(extra));
  const axes = {};
  for (const row of form.querySelectorAll(".axisrow")) {
    const key = row.querySelector("select").value;
    axes[key] = row.querySelector("input").value.split(",").map(parseValue).filter(x => x !== undefined);
  }
  const body = { name: form.querySelector("#f-name").value || "sweep", base, axes };
  const acc = form.querySelector("#f-accuracy").value;
  if (acc) body.accuracy = acc;
  return body;
}

function showFieldErrors(form, err) {
  form.querySelectorAll(".field").forEach(f => { f.classList.remove("bad"); const m = f.querySelector(".msg"); if (m) m.textContent = ""; });
  const list = (err.body && err.body.errors) || (err.body ? [{ field: err.body.field || "", message: err.body.message }] : []);
  const general = [];
  for (const e of list) {
    // "base.lambda" → the lambda field; "axes.lambda[2]" → the lambda axis row.
    const name = (e.field || "").replace(/^base\./, "").replace(/\[\d+\]$/, "");
    const target = form.querySelector(`[data-field="${CSS.escape(name)}"]`) || form.querySelector(`[data-field="${CSS.escape(e.field || "")}"]`);
    if (target) { target.classList.add("bad"); target.querySelector(".msg").textContent = e.message; }
    else general.push(`${e.field ? e.field + ": " : ""}${e.message}`);
  }
  form.querySelector("#dryrun").replaceChildren(general.length ? el("span", { class: "err" }, general.join("; ")) : el("span", { class: "err" }, "fix the marked fields"));
}

function submitForm() {
  const form = el("form", { class: "card", id: "submit", onsubmit: ev => ev.preventDefault() },
    el("h2", {}, "New sweep"),
    el("div", { class: "grid" },
      field("name", "name", "my sweep"),
      field("accuracy", "accuracy (sets R0 when not given)", "", el("select", { id: "f-accuracy" }, ["", "draft", "standard", "paper"].map(a => el("option", { value: a }, a || "(core default R0 = 20)")))),
      FORM_KEYS.map(([k, label, ph]) => field(k, label, ph))),
    el("h2", { style: "margin-top:.8rem" }, "Axes"),
    el("div", { id: "axes" }, axisRow()),
    el("button", { class: "secondary", type: "button", onclick: () => form.querySelector("#axes").append(axisRow("ca", "1, 10")) }, "add axis"),
    el("div", { class: "field", "data-field": "extra", style: "margin-top:.6rem" }, el("label", { for: "f-extra" }, "more parameters (JSON object, e.g. {\"tau_out\": 0.8})"), el("textarea", { id: "f-extra", rows: 2 }), el("div", { class: "msg" })),
    el("div", { style: "display:flex;gap:.6rem;align-items:center;margin-top:.6rem" },
      el("button", { id: "check", type: "button" }, "check (dry run)"),
      el("button", { id: "go", type: "button", disabled: true }, "submit"),
      el("span", { id: "dryrun", class: "note" }, "The dry run shows the job count and the cost before anything is stored.")));
  let checked = null;
  form.addEventListener("input", () => { checked = null; form.querySelector("#go").disabled = true; });
  form.querySelector("#check").addEventListener("click", async () => {
    let body;
    try { body = readForm(form); } catch (e) { showFieldErrors(form, { body: { field: "extra", message: "not valid JSON: " + e.message } }); return; }
    try {
      const d = await api("/api/sweeps?dry_run=true", { method: "POST", body });
      form.querySelectorAll(".field").forEach(f => { f.classList.remove("bad"); const m = f.querySelector(".msg"); if (m) m.textContent = ""; });
      const cpu = d.estimated_cpu_seconds;
      const warn = [...new Set(d.points.flatMap(p => p.warnings))];
      form.querySelector("#dryrun").replaceChildren(el("span", { class: "ok" }, `${d.jobs} jobs, ${d.cached} cached, about ${cpu < 120 ? cpu.toFixed(0) + " CPU seconds" : (cpu / 3600).toFixed(2) + " CPU hours"}`),
        warn.length ? el("span", { class: "note" }, " — " + warn.join("; ")) : "");
      checked = body;
      form.querySelector("#go").disabled = false;
    } catch (e) { if (e.status === 401) showError(form.querySelector("#dryrun"), e); else showFieldErrors(form, e); }
  });
  form.querySelector("#go").addEventListener("click", async () => {
    if (!checked) return;
    try {
      const r = await api("/api/sweeps", { method: "POST", body: checked });
      location.hash = `#/sweep/${r.id}`;
    } catch (e) { if (e.status === 401) showError(form.querySelector("#dryrun"), e); else showFieldErrors(form, e); }
  });
  return form;
}

// ---------------------------------------------------------------- sweep page
// Error bars as a tiny Chart.js plugin: each data point may carry yErr.
const errorBars = {
  id: "errorBars",
  afterDatasetsDraw(chart) {
    const { ctx, scales: { y }, chartArea: a } = chart;
    ctx.save();
    ctx.beginPath(); ctx.rect(a.left, a.top, a.right - a.left, a.bottom - a.top); ctx.clip();
    chart.data.datasets.forEach((ds, i) => {
      if (!chart.isDatasetVisible(i) || ds.isReference) return;
      chart.getDatasetMeta(i).data.forEach((pt, j) => {
        const d = ds.data[j];
        if (!d || d.yErr == null || d.y == null) return;
        const top = y.getPixelForValue(d.y + d.yErr), bottom = y.getPixelForValue(d.y - d.yErr);
        ctx.strokeStyle = ds.borderColor; ctx.lineWidth = 1.2;
        ctx.beginPath(); ctx.moveTo(pt.x, top); ctx.lineTo(pt.x, bottom);
        ctx.moveTo(pt.x - 4, top); ctx.lineTo(pt.x + 4, top); ctx.moveTo(pt.x - 4, bottom); ctx.lineTo(pt.x + 4, bottom);
        ctx.stroke();
      });
    });
    ctx.restore();
  },
};

const SERIES_COLOURS = ["#1b5e8a", "#e07b00", "#2e7d32", "#8e24aa", "#00838f", "#6d4c41", "#c2185b", "#455a64"];

function legendLabels(series) {
  // Only the fixed parameters that differ between series make a useful legend.
  const keys = new Set();
  series.forEach(s => Object.keys(s.fixed).forEach(k => keys.add(k)));
  const varying = [...keys].filter(k => new Set(series.map(s => JSON.stringify(s.fixed[k]))).size > 1).sort();
  return series.map(s => varying.length ? varying.map(k => `${k} = ${s.fixed[k]}`).join(", ") : Object.entries(s.fixed).map(([k, v]) => `${k}=${v}`).join(", ") || "all points");
}

function sweepView(id) {
  const v = clearView();
  const head = el("div", { class: "card" }, el("h1", {}, "Sweep"), el("div", { id: "sweephead" }, "loading…"));
  const plotCard = el("div", { class: "card" },
    el("div", { class: "controls" },
      el("div", { class: "field" }, el("label", {}, "y"), el("select", { id: "ysel" }, Object.entries(Y_LABELS).map(([k, l]) => el("option", { value: k }, l)))),
      el("div", { class: "field" }, el("label", {}, "x axis"), el("select", { id: "xsel" })),
      el("div", { class: "field" }, el("label", {}, "x scale"), el("select", { id: "xscale" }, el("option", { value: "linear" }, "linear"), el("option", { value: "logarithmic" }, "log"))),
      el("div", { class: "field", id: "aggbox", style: "display:none" }, el("label", {}, "seeds"), el("select", { id: "agg" }, el("option", { value: "" }, "each"), el("option", { value: "seed" }, "average"))),
      el("span", { class: "spacer", style: "flex:1" }),
      el("a", { id: "dlcsv", href: "#" }, "CSV"), el("a", { id: "dljson", href: "#" }, "JSON")),
    el("div", { class: "legend-regime" }, Object.entries(REGIME_COLOURS).filter(([k]) => k !== "none").map(([k, c]) => el("span", {}, el("i", { style: `background:${c}` }), k.replace("_", "-")))),
    el("div", { class: "plot", id: "curve" }, el("canvas", { id: "curvecanvas" })),
    el("p", { class: "note", id: "curvenote" }));
  const jobsCard = el("div", { class: "card" }, el("h2", {}, "Jobs"), el("div", { id: "jobs" }));
  v.append(head, plotCard, jobsCard);
  let sweep = null, chart = null, lastKey = "";

  async function drawCurve() {
    const x = document.getElementById("xsel").value, y = document.getElementById("ysel").value;
    const agg = document.getElementById("agg").value;
    if (!x) { document.getElementById("curvenote").textContent = "This sweep has no axis to plot against; see its jobs below."; return; }
    const q = `x=${encodeURIComponent(x)}&y=${encodeURIComponent(y)}${agg ? "&aggregate=seed" : ""}`;
    document.getElementById("dlcsv").href = `/api/sweeps/${id}/curve?${q}&format=csv`;
    document.getElementById("dljson").href = `/api/sweeps/${id}/curve?${q}`;
    document.getElementById("dlcsv").setAttribute("download", `${sweep.name || "curve"}.csv`);
    document.getElementById("dljson").setAttribute("download", `${sweep.name || "curve"}.json`);
    const c = await api(`/api/sweeps/${id}/curve?${q}`);
    const labels = legendLabels(c.series);
    const datasets = c.series.map((s, i) => {
      const col = SERIES_COLOURS[i % SERIES_COLOURS.length];
      const pts = s.points.filter(p => p.y !== null).map(p => ({ x: p.x, y: p.y, yErr: p.y_err, regime: p.regime, job: p.job_id }));
      return { label: labels[i], data: pts, borderColor: col, backgroundColor: col, showLine: true, tension: 0,
        pointBackgroundColor: pts.map(p => REGIME_COLOURS[p.regime] || "#000"), pointBorderColor: pts.map(p => REGIME_COLOURS[p.regime] || "#000"), pointRadius: 5 };
    });
    const xs = c.series.flatMap(s => s.points.map(p => p.x));
    if (y === "eta" && xs.length) {
      datasets.push({ label: "η = 2 (2D Einstein)", data: [{ x: Math.min(...xs), y: 2 }, { x: Math.max(...xs), y: 2 }], borderColor: "#999", borderDash: [6, 4], pointRadius: 0, showLine: true, isReference: true });
    }
    const done = datasets.filter(d => !d.isReference).reduce((n, d) => n + d.data.length, 0);
    const total = c.series.reduce((n, s) => n + s.points.length, 0);
    const box = document.getElementById("curve");
    box.setAttribute("data-points", String(done));
    box.setAttribute("data-series", String(c.series.length));
    document.getElementById("curvenote").textContent = `${done} of ${total} points computed. Points coloured by regime; bars are standard errors.`;
    const scaleType = document.getElementById("xscale").value;
    if (chart) { chart.data.datasets = datasets; chart.options.scales.x.type = scaleType; chart.options.scales.y.title.text = Y_LABELS[y]; chart.options.scales.x.title.text = x; chart.update("none"); return; }
    chart = new Chart(document.getElementById("curvecanvas"), {
      type: "scatter", data: { datasets }, plugins: [errorBars],
      options: { animation: false, maintainAspectRatio: false,
        scales: { x: { type: scaleType, title: { display: true, text: x } }, y: { title: { display: true, text: Y_LABELS[y] } } },
        plugins: { legend: { labels: { filter: it => true } }, tooltip: { callbacks: { label: ctx => { const d = ctx.raw; return `${ctx.dataset.label}: x=${fmt(d.x)}, y=${fmt(d.y)}${d.yErr != null ? " ± " + fmt(d.yErr, 2) : ""} ${d.regime || ""}`; } } } },
        onClick: (ev, items) => { const it = items[0]; if (it) { const d = chart.data.datasets[it.datasetIndex].data[it.index]; if (d.job) location.hash = `#/job/${d.job}`; } } } });
    charts.push(chart);
    window.rheosweep.curveChart = chart;
  }

  ["ysel", "xsel", "xscale", "agg"].forEach(i => document.getElementById(i).addEventListener("change", () => { lastKey = ""; drawCurve().catch(e => showError(document.getElementById("curvenote"), e)); }));

  every(2500, async () => {
    try {
      sweep = await api(`/api/sweeps/${id}`);
      const axes = Object.keys(sweep.axes || {});
      const xsel = document.getElementById("xsel");
      if (xsel.options.length === 0) {
        axes.filter(a => (sweep.axes[a] || []).every(v => typeof v === "number")).forEach(a => xsel.append(el("option", { value: a }, a)));
        if (axes.includes("seed")) document.getElementById("aggbox").style.display = "";
      }
      const active = sweep.counts.queued + sweep.counts.running > 0;
      document.getElementById("sweephead").replaceChildren(
        el("h1", {}, sweep.name || "(unnamed)"),
        el("dl", { class: "kv" }, el("dt", {}, "created"), el("dd", {}, new Date(sweep.created_at).toLocaleString()),
          el("dt", {}, "base"), el("dd", {}, JSON.stringify(sweep.base)), el("dt", {}, "axes"), el("dd", {}, JSON.stringify(sweep.axes)),
          el("dt", {}, "accuracy"), el("dd", {}, sweep.accuracy || "—"), el("dt", {}, "jobs"), el("dd", {}, chips(sweep.counts)),
          el("dt", {}, "progress"), el("dd", {}, bar(sweep.progress))),
        active ? el("button", { class: "danger", style: "margin-top:.6rem", onclick: async () => { try { await api(`/api/sweeps/${id}/cancel`, { method: "POST", body: {} }); } catch (e) { alert(e.message); } } }, "cancel sweep") :
          (sweep.counts.failed + sweep.counts.cancelled > 0 ? el("button", { style: "margin-top:.6rem", onclick: async () => { try { await api(`/api/sweeps/${id}/retry`, { method: "POST", body: {} }); } catch (e) { alert(e.message); } } }, "retry failed and cancelled") : ""));
      const key = JSON.stringify(sweep.counts);
      if (key !== lastKey) { lastKey = key; await drawCurve(); await drawJobs(); }
      else if (active) await drawJobs();
    } catch (e) { showError(document.getElementById("sweephead"), e); }
  });

  async function drawJobs() {
    const jobs = await Promise.all(sweep.jobs.map(j => api(`/api/jobs/${j}`)));
    document.getElementById("jobs").replaceChildren(el("table", {},
      el("thead", {}, el("tr", {}, ["job", "parameters", "state", "progress", "η", "regime"].map(h => el("th", {}, h)))),
      el("tbody", {}, jobs.map(j => {
        const axesVals = Object.keys(sweep.axes || {}).map(a => `${a}=${j.params[a]}`).join(", ");
        return el("tr", {}, el("td", {}, el("a", { href: `#/job/${j.id}`, class: "joblink" }, j.id.slice(0, 8))), el("td", {}, axesVals),
          el("td", {}, el("span", { class: "chip " + j.state }, j.state)), el("td", {}, bar(j.progress)),
          el("td", {}, j.result ? `${fmt(j.result.eta)} ± ${fmt(j.result.eta_stderr, 2)}` : (j.eta_so_far != null ? `(${fmt(j.eta_so_far)})` : "—")),
          el("td", {}, j.result ? j.result.regime : (j.error ? el("span", { class: "err" }, j.error.error) : "—")));
      }))));
  }
}

// ---------------------------------------------------------------- job page
function lineChart(canvas, xs, series, yLabel) {
  const chart = new Chart(canvas, {
    type: "line",
    data: { labels: xs, datasets: series.map((s, i) => ({ label: s.label, data: s.data, borderColor: SERIES_COLOURS[i % SERIES_COLOURS.length], pointRadius: 0, borderWidth: 1.5 })) },
    options: { animation: false, maintainAspectRatio: false, parsing: true,
      scales: { x: { type: "linear", title: { display: true, text: "strain γt" } }, y: { title: { display: true, text: yLabel } } },
      plugins: { legend: { display: series.length > 1 && series.length <= 12 } } },
  });
  charts.push(chart);
  return chart;
}

function pressureImage(p) {
  const c = document.createElement("canvas");
  c.width = p.nx; c.height = p.ny;
  const ctx = c.getContext("2d"), img = ctx.createImageData(p.nx, p.ny);
  const mean = p.data.reduce((a, b) => a + b, 0) / p.data.length;
  const amp = Math.max(1e-300, ...p.data.map(v => Math.abs(v - mean)));
  for (let y = 0; y < p.ny; y++) for (let x = 0; x < p.nx; x++) {
    const t = Math.max(-1, Math.min(1, (p.data[y * p.nx + x] - mean) / amp));
    const o = 4 * ((p.ny - 1 - y) * p.nx + x); // y up
    const [r, g, b] = t < 0 ? [255 * (1 + t), 255 * (1 + t), 255] : [255, 255 * (1 - t), 255 * (1 - t)];
    img.data[o] = r; img.data[o + 1] = g; img.data[o + 2] = b; img.data[o + 3] = 255;
  }
  ctx.putImageData(img, 0, 0);
  return c.toDataURL("image/png");
}

function shapeSvg(snap) {
  const NS = "http://www.w3.org/2000/svg";
  const { lx, ly } = snap;
  const svg = document.createElementNS(NS, "svg");
  svg.setAttribute("viewBox", `-0.5 -0.5 ${lx} ${ly}`);
  const add = (tag, attrs) => { const e = document.createElementNS(NS, tag); for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v); svg.append(e); return e; };
  if (snap.fields && snap.fields.pressure) add("image", { href: pressureImage(snap.fields.pressure), x: -0.5, y: -0.5, width: lx, height: ly, preserveAspectRatio: "none", style: "image-rendering:pixelated" });
  const g = add("g", { transform: `translate(0 ${ly - 1}) scale(1 -1)` });
  let drawn = 0;
  for (const ves of snap.vesicles) {
    for (const shift of [-lx, 0, lx]) {
      const pts = ves.x.map((x, i) => `${(x + shift).toFixed(2)},${ves.y[i].toFixed(2)}`).join(" ");
      const poly = document.createElementNS(NS, "polygon");
      poly.setAttribute("points", pts); poly.setAttribute("fill", "rgba(46,125,50,0.25)"); poly.setAttribute("stroke", "#1b5e20"); poly.setAttribute("stroke-width", String(Math.max(lx, ly) / 300));
      poly.setAttribute("class", shift === 0 ? "vesicle" : "image");
      g.append(poly);
    }
    drawn++;
  }
  add("rect", { x: -0.5, y: -0.5, width: lx, height: ly, fill: "none", stroke: "#333", "stroke-width": String(Math.max(lx, ly) / 200) });
  return { svg, drawn };
}

function jobView(id) {
  const v = clearView();
  const head = el("div", { class: "card" }, el("h1", {}, "Job ", el("code", {}, id.slice(0, 8))), el("div", { id: "jobhead" }, "loading…"));
  const plots = el("div", { class: "twocol" },
    el("div", { class: "card" }, el("h2", {}, "η(t)"), el("div", { class: "plot small" }, el("canvas", { id: "etat" }))),
    el("div", { class: "card" }, el("h2", {}, "θ(t)"), el("div", { class: "plot small" }, el("canvas", { id: "thetat" }))));
  const shape = el("div", { class: "card" }, el("h2", {}, "Vesicles in the channel (final state; colour: pressure)"), el("div", { id: "shape" }, el("p", { class: "note" }, "drawn once the job has succeeded")));
  v.append(head, plots, shape);
  let drawn = false;
  every(2000, async () => {
    try {
      const j = await api(`/api/jobs/${id}`);
      const d = j.derived || {};
      const keys = ["lx", "ly", "chi", "phi", "n_vesicles", "tau_in", "tau_out", "nu_out", "shear_rate", "kappa", "u_wall", "mach", "nodes_per_vesicle", "steps_total"];
      const r = j.result;
      document.getElementById("jobhead").replaceChildren(
        el("p", {}, el("span", { class: "chip " + j.state }, j.state), " ", bar(j.progress), " ", j.sweeps.map(s => el("a", { href: `#/sweep/${s}`, style: "margin-right:.5rem" }, "sweep " + s.slice(0, 8)))),
        j.state === "running" ? el("p", { class: "note" }, `on ${j.owner || "?"}, claim ${j.attempt}; step ${j.step}` + (j.checkpoint_step != null ? `, checkpoint at step ${j.checkpoint_step}` : "")) : "",
        j.error ? el("div", { class: "errorbox" }, el("strong", {}, j.error.error), j.error.reason ? ` (${j.error.reason} at step ${j.error.step})` : "", ": ", j.error.message) : "",
        r ? el("dl", { class: "kv" }, [["η", `${fmt(r.eta)} ± ${fmt(r.eta_stderr, 2)}`], ["η*/η0", `${fmt(r.eta_star, 6)} ± ${fmt(r.eta_star_stderr, 2)}`], ["regime", r.regime], ["θ", r.theta_mean == null ? "—" : fmt(r.theta_mean) + "°"], ["δ/R0", fmt(r.free_layer)], ["wall time", fmt(r.wall_seconds) + " s"], ["MLUPS", fmt(r.mlups)]].flatMap(([k, val]) => [el("dt", {}, k), el("dd", {}, val)])) : "",
        el("h2", { style: "margin-top:.8rem" }, "Lattice parameters"),
        el("dl", { class: "kv" }, keys.filter(k => k in d).flatMap(k => [el("dt", {}, k), el("dd", {}, fmt(d[k], 5))])),
        (j.warnings || []).length ? el("div", {}, el("h2", { style: "margin-top:.8rem" }, "Warnings"), el("ul", {}, j.warnings.map(w => el("li", {}, w)))) : "",
        el("details", {}, el("summary", {}, "parameters"), el("pre", {}, JSON.stringify(j.params, null, 1))));
      if (j.state === "succeeded" && !drawn) {
        drawn = true;
        const s = await api(`/api/jobs/${id}/series`);
        const eta = s.eta || s.eta_star;
        lineChart(document.getElementById("etat"), [], [{ label: s.eta ? "η" : "η*/η0", data: s.strain.map((t, i) => ({ x: t, y: eta[i] })) }], s.eta ? "η(t)" : "η*(t)/η0");
        const nv = s.theta.length ? s.theta[0].length : 0;
        lineChart(document.getElementById("thetat"), [], Array.from({ length: nv }, (_, k) => ({ label: `vesicle ${k}`, data: s.strain.map((t, i) => ({ x: t, y: s.theta[i][k] })) })), "θ (degrees)");
        const snap = await api(`/api/jobs/${id}/snapshot?fields=pressure`);
        const { svg, drawn: n } = shapeSvg(snap);
        const box = document.getElementById("shape");
        box.replaceChildren(svg, el("p", { class: "note" }, `γt = ${fmt(snap.strain)}; ${snap.lx}×${snap.ly} lattice, walls at the bottom (at rest) and top (moving →).`));
        box.setAttribute("data-vesicles", String(n));
      }
      if (j.state !== "queued" && j.state !== "running") { clearInterval(timer); timer = null; }
    } catch (e) { showError(document.getElementById("jobhead"), e); }
  });
}

// ---------------------------------------------------------------- routing
function route() {
  const h = location.hash || "#/";
  let m;
  if ((m = h.match(/^#\/sweep\/([0-9a-f-]+)$/))) sweepView(m[1]);
  else if ((m = h.match(/^#\/job\/([0-9a-f-]+)$/))) jobView(m[1]);
  else sweepsView();
}

document.getElementById("token").value = token();
document.getElementById("token").addEventListener("change", e => { localStorage.setItem("rheosweep.token", e.target.value.trim()); route(); });
window.addEventListener("hashchange", route);
route();
