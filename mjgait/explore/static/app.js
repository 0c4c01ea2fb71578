// mjgait explorer page: sliders -> /api/gait (warm-started on the server), the walker drawn on a
// canvas from the returned trajectory points, plots with plotly.js (served from the plotly package).
"use strict";

const MEASURES = [
  ["speed_m_s", "speed", "m/s", 3], ["step_frequency_steps_s", "step frequency", "steps/s", 3],
  ["step_length_m", "step length", "m", 3], ["peak_knee_flexion_deg", "peak knee flexion (PKFS)", "°", 2],
  ["delta_kfs_deg", "swing knee flexion (ΔKFS)", "°", 2], ["peak_knee_flexion_pct", "PKFS at", "% cycle", 1],
  ["knee_strike_pct", "knee strike at", "% cycle", 1], ["foot_clearance_mm", "foot clearance (60–90 %)", "mm", 2],
  ["energy_J.pushoff", "push-off work", "J", 2], ["energy_J.heel_strike_loss", "heel-strike loss", "J", 2],
  ["energy_J.knee_strike_loss", "knee-strike loss", "J", 2],
];
const LABELS = { crouch_deg: "crouch", pushoff_Ns: "push-off", hip_k_Nm_per_rad: "hip stiffness" };
// One colour meaning everywhere, the videos' (GET /api/meta "colours", from mjgait.viz.playback): the
// stance leg in one colour, the swing leg in the other, so the legs swap colours at each heel strike.
// By role, not by physical leg, because what the explorer is about, the swing knee's flexion (ΔKFS),
// is a property of the swing phase: the leg in swing is the one to watch. The knee curve follows one
// leg over its cycle, so it is drawn in the stance colour to 50 % (toe-off) and the swing colour after,
// and a ring on the canvas marks the knee it follows.
const S = {
  meta: null, colours: { stance: "#296bd9", swing: "#f2801a" }, words: {}, values: {}, shown: null, ref: null,
  refKey: null, mujoco: null, edge: null, edgeKey: null, edgeCtl: null, invalid: {},
  inflight: false, pending: false, paused: false, simTime: 0, lastFrame: null, lastCursor: 0,
};

const $ = (id) => document.getElementById(id);
const get = (obj, key) => key.split(".").reduce((o, k) => (o == null ? o : o[k]), obj);
const fmt = (x, d) => (x == null || Number.isNaN(x) ? "–" : Number(x).toFixed(d));
const unitText = (u) => (u === "deg" ? "°" : u);
const withUnit = (x, u) => `${x}${unitText(u) === "°" ? "" : " "}${unitText(u)}`;
function query(v) {
  return `crouch=${v.crouch}&pushoff=${v.pushoff}&hip_k=${v.hip_k}`;
}
async function getJSON(url, signal, opts = {}) {
  const r = await fetch(url, { ...opts, signal });
  let body;
  try { body = await r.json(); } catch (err) { throw new Error(`HTTP ${r.status} (not JSON)`); }
  if (!r.ok) throw new Error(body.error || `HTTP ${r.status}`);
  return body;
}
function setStatus(text, state) {
  const el = $("status");
  el.textContent = text;
  el.dataset.state = state;
}
// a status in the clinician's words (the server's table) with its key beside it
function words(status) {
  return `${S.words[status] || status} [${status}]`;
}

// --- sliders and their number boxes ----------------------------------------------------------
function buildSliders() {
  const box = $("sliders");
  for (const s of S.meta.sliders) {
    const start = urlSliderValue(s);  // patient.js: the URL's value, else the default
    S.values[s.query] = start;
    const div = document.createElement("div");
    div.className = "slider";
    const label = LABELS[s.field] || s.field;
    div.innerHTML = `<label for="slider-${s.query}">${label} (${unitText(s.unit)})</label>
      <div class="track"><input type="range" id="slider-${s.query}" min="${s.min}" max="${s.max}" step="${s.step}"
        value="${start}"><div class="shade" id="shade-${s.query}"></div></div>
      <input type="number" id="num-${s.query}" min="${s.min}" max="${s.max}" step="${s.step}" value="${start}">
      <div class="input-error" id="err-${s.query}" role="alert"></div>`;
    box.appendChild(div);
    const range = div.querySelector("input[type=range]"), num = div.querySelector("input[type=number]");
    range.addEventListener("input", () => { num.value = range.value; setInvalid(s, null); moved(s.query, range.value); });
    num.addEventListener("input", () => checkBox(s, num, false));
    num.addEventListener("change", () => checkBox(s, num, true));
  }
}
// the box's text as a number inside the slider's range, or the message that says why not
function validate(s, num) {
  const label = LABELS[s.field] || s.field, text = num.value.trim();
  const range = `${s.min}–${withUnit(s.max, s.unit)}`;
  if (text === "" || num.validity.badInput) return { message: `${label}: enter a number, ${range}` };
  const x = Number(text);
  if (!Number.isFinite(x)) return { message: `${label}: enter a number, ${range}` };
  if (x < s.min || x > s.max) return { message: `${label} ${withUnit(text, s.unit)} is out of range: ${range}` };
  return { value: x };
}
function checkBox(s, num, commit) {
  const r = validate(s, num);
  if (r.message) { setInvalid(s, r.message); return; }
  setInvalid(s, null);
  if (!commit) return;
  $(`slider-${s.query}`).value = r.value;
  moved(s.query, r.value);
}
function setInvalid(s, message) {
  const num = $(`num-${s.query}`), err = $(`err-${s.query}`);
  err.textContent = message || "";
  num.classList.toggle("invalid", !!message);
  if (message) S.invalid[s.query] = message; else delete S.invalid[s.query];
  markShown();
  if (message) setStatus("not solved: a box holds no valid value", "error");
}
function moved(q, value) {
  S.values[q] = Number(value);
  if (Object.keys(S.invalid).length) { markShown(); return; }
  requestSolve();
}

// --- solving -----------------------------------------------------------------------------------
function requestSolve() {
  if (S.inflight) { S.pending = true; return; }
  S.inflight = true;
  solve().finally(() => {
    S.inflight = false;
    if (S.pending) { S.pending = false; requestSolve(); }
  });
}
function paramsText(p) {
  return `crouch ${p.crouch_deg}°, push-off ${p.pushoff_Ns} N s, hip k ${p.hip_k_Nm_per_rad} N m/rad`;
}
async function solve() {
  const v = { ...S.values };
  setStatus(`solving crouch ${v.crouch}°, push-off ${v.pushoff} N s, hip k ${v.hip_k} N m/rad…`, "solving");
  let g;
  try {
    g = await getJSON(`/api/gait?${query(v)}`);
  } catch (err) {
    setStatus(`error: ${err.message}`, "error");
    return;
  }
  const key = `${v.pushoff}|${v.hip_k}`;
  if (S.refKey !== key) {
    S.refKey = key;
    getJSON(`/api/gait?${query({ ...v, crouch: 0 })}`).then((r) => { S.ref = r.periodic ? r : null; drawKnee(); })
      .catch(() => { S.ref = null; });
    requestEdge(v);
  }
  S.last = { g, v };
  writeUrl();
  if (g.periodic && g.trajectory) {
    S.shown = g;
    S.mujoco = null;
  }
  $("solved").dataset.crouch = v.crouch;
  $("solved").dataset.pushoff = v.pushoff;
  $("solved").dataset.hipK = v.hip_k;
  markShown();
  clearDifference();
  drawAll();
  updateShades();
  updateDownloads();
  const how = g.cached ? "cached" : `in ${fmt(g.solve_time_s * 1000, 0)} ms`;
  setStatus(`${g.periodic ? "solved" : "no gait"} ${how}`, g.periodic ? "ok" : "error");
}
// the note above the measures, and whether the gait shown is the one the inputs ask for
function markShown() {
  const note = $("gait-note"), last = S.last, bad = Object.values(S.invalid);
  let stale = false, text = "";
  if (last && !(last.g.periodic && last.g.trajectory)) {
    stale = true;
    const v = last.v, g = last.g;
    text = `No gait at crouch ${v.crouch}°, push-off ${v.pushoff} N s, hip k ${v.hip_k} N m/rad: ${words(g.status)}.`;
    note.title = g.reason || "";
  } else if (last && !last.g.stable) {
    text = `Periodic but unstable: ${words(last.g.status)}.`;
    note.title = last.g.reason || "";
  } else {
    note.title = "";
  }
  if (bad.length) {
    stale = true;
    text = `${bad.join("; ")}.${text ? " " + text : ""}`;
  }
  if (stale && S.shown) text += ` Showing the last good gait (${paramsText(S.shown.params)}), marked as stale.`;
  note.textContent = text;
  note.className = stale || (last && !last.g.stable) ? "note stale" : "note";
  $("measures").classList.toggle("stale", stale);
  $("solved").dataset.state = stale ? "stale" : "ok";
}
async function requestEdge(v) {
  const key = `${v.pushoff}|${v.hip_k}`;
  if (S.edgeCtl) S.edgeCtl.abort(); // nobody needs the old edge: the server drops or stops its job
  const ctl = new AbortController();
  S.edgeKey = key;
  S.edgeCtl = ctl;
  S.edge = null;
  updateShades();
  $("edge").textContent = "range edge: locating…";
  delete $("edge").dataset.edge;
  try {
    const e = await getJSON(`/api/edge?pushoff=${v.pushoff}&hip_k=${v.hip_k}`, ctl.signal);
    if (S.edgeKey !== key) return;
    S.edge = e;
    $("edge").textContent = e.edge_deg == null ? `no stable gait even at crouch 0: ${words(e.status)}`
      : e.kind ? `stable up to ${fmt(e.edge_deg, 2)}° crouch: ${e.kind.replace("_", " ")} (${e.meaning})`
      : `stable up to ${fmt(e.edge_deg, 1)}° crouch at this push-off and stiffness` +
        (e.status ? ` (beyond: ${words(e.status)})` : "");
    $("edge").dataset.edge = e.edge_deg;
    updateShades();
  } catch (err) {
    if (err.name !== "AbortError") $("edge").textContent = `range edge: ${err.message}`;
  }
}

// --- the parts of each slider with no stable gait ------------------------------------------------
// [lo, hi] of the stable cells of a map along its parameter at the map column nearest this crouch,
// widened by half a grid step each side (the edge lies between grid points); null where none is stable
function mapStable(which) {
  const mp = S.maps[which], cs = S.maps.crouch_deg;
  let j = 0;
  for (let i = 1; i < cs.length; i++) if (Math.abs(cs[i] - S.values.crouch) < Math.abs(cs[j] - S.values.crouch)) j = i;
  const ok = mp.values.filter((_, i) => mp.delta_kfs_deg[i][j] != null);
  if (!ok.length) return null;
  const half = (mp.values[1] - mp.values[0]) / 2;
  return [Math.min(...ok) - half, Math.max(...ok) + half];
}
function stableRange(q) {
  if (q === "crouch") {
    if (!S.edge) return undefined; // not known yet: nothing shaded
    return S.edge.edge_deg == null ? null : [-Infinity, S.edge.edge_deg];
  }
  return mapStable(q === "pushoff" ? "pushoff" : "hip_k");
}
function updateShades() {
  for (const s of S.meta.sliders) {
    const el = $(`shade-${s.query}`), st = stableRange(s.query);
    const pct = (x) => (100 * (Math.min(s.max, Math.max(s.min, x)) - s.min)) / (s.max - s.min);
    const bad = [];
    if (st === null) bad.push([s.min, s.max]);
    else if (st !== undefined) {
      if (st[0] > s.min) bad.push([s.min, Math.min(s.max, st[0])]);
      if (st[1] < s.max) bad.push([Math.max(s.min, st[1]), s.max]);
    }
    const stops = ["transparent 0%"];
    for (const [a, b] of bad) stops.push(`transparent ${pct(a)}%`, `var(--unstable) ${pct(a)}%`,
      `var(--unstable) ${pct(b)}%`, `transparent ${pct(b)}%`);
    stops.push("transparent 100%");
    el.style.background = `linear-gradient(to right, ${stops.join(", ")})`;
    el.dataset.unstable = bad.map(([a, b]) => `${fmt(a, 2)}-${fmt(b, 2)}`).join(",");
    el.title = bad.length ? `no stable gait: ${bad.map(([a, b]) => `${fmt(a, 1)}–${withUnit(fmt(b, 1), s.unit)}`)
      .join(", ")}` : "";
  }
}

// --- tables ----------------------------------------------------------------------------------
function drawMeasures() {
  const g = S.shown, tb = $("measures").querySelector("tbody");
  if (!g) return;
  let html = "";
  for (const [key, label, unit, d] of MEASURES) {
    const x = get(g, key);
    html += `<tr><td>${label}</td><td id="m-${key.replace(".", "-")}" data-value="${x}">${fmt(x, d)}</td><td>${unit}</td></tr>`;
  }
  html += `<tr><td>Floquet |λ|</td><td id="m-floquet">${g.floquet_abs.map((a) => fmt(a, 3)).join(" ")}</td><td></td></tr>`;
  html += `<tr><td>stable</td><td id="m-stable">${g.stable ? "yes" : "no"}</td><td></td></tr>`;
  tb.innerHTML = html;
}
function clearDifference() {
  $("difference").querySelector("tbody").innerHTML = "";
  $("mj-status").textContent = "";
}
async function crossCheck() {
  const v = { ...S.values };
  $("mj-status").textContent = "MuJoCo running in the background…";
  $("mj-status").dataset.state = "running";
  let c;
  try { c = await getJSON(`/api/compare?${query(v)}`); } catch (err) {
    $("mj-status").textContent = `error: ${err.message}`;
    $("mj-status").dataset.state = "error";
    return;
  }
  if (`${query(v)}` !== `${query(S.values)}`) { $("mj-status").textContent = "(parameters moved on; press again)"; return; }
  S.mujoco = c.mujoco.periodic ? c.mujoco : null;
  let html = "";
  for (const [key, label, , d] of MEASURES) {
    const dx = get(c.difference, key);
    html += `<tr><td>${label}</td><td>${fmt(get(c.analytic, key), d)}</td><td>${fmt(get(c.mujoco, key), d)}</td>` +
      `<td id="diff-${key.replace(".", "-")}" data-value="${dx}">${fmt(dx, d + 1)}</td></tr>`;
  }
  $("difference").querySelector("tbody").innerHTML = html;
  const how = c.mujoco.cached ? "cached" : `solved in ${fmt(c.mujoco.solve_time_s, 2)} s`;
  $("mj-status").textContent = c.mujoco.periodic ? `MuJoCo: ${c.mujoco.status}, ${how}`
    : `MuJoCo found no gait: ${words(c.mujoco.status)}`;
  $("mj-status").dataset.state = "done";
  drawKnee();
}

// --- downloads ---------------------------------------------------------------------------------
const FIGURES = [["knee-plot", "knee curve"], ["floquet-plot", "Floquet"], ["map-pushoff", "map push-off"],
  ["map-hipk", "map stiffness"]];
function save(blob, name) {
  const a = document.createElement("a");
  a.href = URL.createObjectURL(blob);
  a.download = name;
  document.body.appendChild(a);
  a.click();
  setTimeout(() => { URL.revokeObjectURL(a.href); a.remove(); }, 1000);
}
function stem() {
  const p = S.shown.params;
  return `mjgait_crouch${p.crouch_deg}_pushoff${p.pushoff_Ns}_hipk${p.hip_k_Nm_per_rad}`;
}
function buildDownloads() {
  const box = $("figure-downloads");
  for (const [div, label] of FIGURES) {
    const span = document.createElement("span");
    span.className = "fig-dl";
    span.innerHTML = `${label} <button type="button" data-format="png">PNG</button>` +
      `<button type="button" data-format="svg">SVG</button>`;
    for (const b of span.querySelectorAll("button")) {
      b.id = `fig-${div}-${b.dataset.format}`;
      b.addEventListener("click", () => {
        if (S.shown) Plotly.downloadImage(div, { format: b.dataset.format, filename: `${stem()}_${div}`, width: 900, height: 500 });
      });
    }
    box.appendChild(span);
  }
  const w = document.createElement("span");
  w.className = "fig-dl";
  w.innerHTML = `walker <button type="button" id="fig-walker-png">PNG</button>`;
  w.querySelector("button").addEventListener("click", () => {
    if (S.shown) $("walker").toBlob((b) => save(b, `${stem()}_walker.png`));
  });
  box.appendChild(w);
  $("dl-mp4").addEventListener("click", downloadVideo);
}
function updateDownloads() {
  const g = S.shown;
  for (const id of ["dl-csv", "dl-mot", "dl-osim"]) {
    const a = $(id);
    if (!g) { a.removeAttribute("href"); continue; }
    const kind = { "dl-csv": "cycle.csv", "dl-mot": "cycle.mot", "dl-osim": "walker.osim" }[id];
    const p = g.params;
    a.href = `/api/download/${kind}?crouch=${p.crouch_deg}&pushoff=${p.pushoff_Ns}&hip_k=${p.hip_k_Nm_per_rad}`;
  }
  $("dl-mp4").disabled = !g;
}
async function downloadVideo() {
  const g = S.shown, st = $("video-status");
  if (!g) return;
  const p = g.params;
  st.textContent = "rendering (a few seconds)…";
  st.dataset.state = "running";
  try {
    const r = await fetch(`/api/download/gait.mp4?crouch=${p.crouch_deg}&pushoff=${p.pushoff_Ns}&hip_k=${p.hip_k_Nm_per_rad}`);
    if (!r.ok) throw new Error((await r.json()).error || `HTTP ${r.status}`);
    save(await r.blob(), `${stem()}_gait.mp4`);
    st.textContent = "saved";
    st.dataset.state = "done";
  } catch (err) {
    st.textContent = `error: ${err.message}`;
    st.dataset.state = "error";
  }
}

// --- plots -----------------------------------------------------------------------------------
const PLOT_CFG = { displayModeBar: false, responsive: true };
const NOW_TRACE = 4; // index of the "now" marker in the knee plot's traces
function drawKnee() {
  const g = S.shown;
  if (!g) return;
  const c = g.cycle, m = g, C = S.colours;
  const part = (swing) => c.pct.map((p, i) => [p, c.knee_deg[i]]).filter(([p]) => (swing ? p >= 50 : p <= 50));
  const st = part(false), sw = part(true);
  const traces = [
    { x: S.ref ? S.ref.cycle.pct : [], y: S.ref ? S.ref.cycle.knee_deg : [], name: "upright (crouch 0)",
      line: { color: "#999", dash: "dash" } },
    { x: st.map((p) => p[0]), y: st.map((p) => p[1]), name: `crouch ${g.params.crouch_deg}°: stance`,
      line: { color: C.stance, width: 3 } },
    { x: sw.map((p) => p[0]), y: sw.map((p) => p[1]), name: "swing", line: { color: C.swing, width: 3 } },
    { x: S.mujoco ? S.mujoco.cycle.pct : [], y: S.mujoco ? S.mujoco.cycle.knee_deg : [], name: "mujoco",
      line: { color: "#555", dash: "dot", width: 2 }, visible: S.mujoco ? true : "legendonly" },
    { x: [0], y: [c.knee_deg[0]], name: "now", mode: "markers", marker: { size: 11, color: C.stance,
      line: { color: "#fff", width: 2 } }, showlegend: false },
  ];
  const crouch = g.params.crouch_deg, pk = m.peak_knee_flexion_deg, pkPct = m.peak_knee_flexion_pct;
  const vline = (x) => ({ type: "line", x0: x, x1: x, yref: "paper", y0: 0, y1: 1, line: { color: "#555", width: 1, dash: "dot" } });
  const layout = {
    title: { text: `knee flexion over the gait cycle${$("solved").dataset.state === "stale" ? " (last good gait)" : ""}`, font: { size: 13 } },
    margin: { l: 45, r: 10, t: 30, b: 38 }, xaxis: { title: { text: "% gait cycle" }, range: [0, 100] },
    yaxis: { title: { text: "knee flexion (°)" } }, legend: { x: 0.02, y: 0.9, bgcolor: "rgba(255,255,255,0.7)" },
    shapes: [vline(0), vline(50), vline(100),
      { type: "line", x0: 0, x1: 100, y0: crouch, y1: crouch, line: { color: "#bbb", width: 1 } }],
    annotations: [
      { x: 0, y: 1, yref: "paper", text: "IC", showarrow: false, xanchor: "left", yanchor: "top" },
      { x: 50, y: 1, yref: "paper", text: "TO", showarrow: false, xanchor: "left", yanchor: "top" },
      { x: 100, y: 1, yref: "paper", text: "IC", showarrow: false, xanchor: "right", yanchor: "top" },
      { x: pkPct, y: pk, text: `PKFS ${fmt(pk, 1)}°`, ax: 40, ay: -22, arrowhead: 2 },
      { x: pkPct, y: crouch, ax: pkPct, ay: pk, axref: "x", ayref: "y", text: "", arrowhead: 3, arrowside: "end+start",
        arrowcolor: "#c0392b" },
      { x: pkPct, y: (pk + crouch) / 2, text: `ΔKFS ${fmt(m.delta_kfs_deg, 2)}°`, showarrow: false, xanchor: "right",
        xshift: -6, font: { color: "#c0392b" } },
    ],
  };
  Plotly.react("knee-plot", traces, layout, PLOT_CFG);
}
function drawFloquet() {
  const g = S.shown;
  const th = Array.from({ length: 121 }, (_, i) => (i * 2 * Math.PI) / 120);
  const z = g ? g.floquet_complex : [];
  const traces = [
    { x: th.map(Math.cos), y: th.map(Math.sin), mode: "lines", line: { color: "#888" }, name: "unit circle" },
    { x: z.map((p) => p[0]), y: z.map((p) => p[1]), mode: "markers", name: "multipliers",
      marker: { size: 10, color: z.map((p) => (Math.hypot(p[0], p[1]) < 1 ? "#2b8a3e" : "#c0392b")) } },
  ];
  Plotly.react("floquet-plot", traces, {
    title: { text: "Floquet multipliers", font: { size: 13 } }, showlegend: false, margin: { l: 35, r: 10, t: 30, b: 30 },
    xaxis: { range: [-1.3, 1.3], zeroline: true }, yaxis: { range: [-1.3, 1.3], scaleanchor: "x", zeroline: true },
  }, PLOT_CFG);
}
function drawMap(div, which, label) {
  const mp = S.maps[which], v = S.values;
  const y = which === "pushoff" ? v.pushoff : v.hip_k;
  Plotly.react(div, [
    { type: "heatmap", x: S.maps.crouch_deg, y: mp.values, z: mp.delta_kfs_deg, colorscale: "Viridis",
      colorbar: { title: { text: "ΔKFS °" }, thickness: 10 }, hoverongaps: false },
    { x: [v.crouch], y: [y], mode: "markers", marker: { symbol: "x", size: 13, color: "#e8364b", line: { width: 2 } },
      name: "now" },
    boundaryTrace(mp),
  ], {
    title: { text: `ΔKFS: crouch × ${label}`, font: { size: 13 } }, margin: { l: 45, r: 10, t: 30, b: 36 },
    xaxis: { title: { text: "crouch (°)" } }, yaxis: { title: { text: `${label} (${mp.unit})` } }, showlegend: false,
  }, PLOT_CFG);
}
// the stable region's crouch edge at each row, located by continuation (GET /api/maps "boundary"),
// drawn over the grid as a curve, each point marked by the edge's kind
const EDGE_SYMBOLS = { fold: "circle", period_doubling: "square", neimark_sacker: "diamond", border: "triangle-up" };
// (joined only between rows of the same kind: a fold curve and a border are different curves)
function boundaryTrace(mp) {
  const pts = [];
  for (const b of (mp.boundary || []).filter((r) => r.edge_value != null)) {
    if (pts.length && pts[pts.length - 1].kind !== b.kind) pts.push({ gap: true });
    pts.push(b);
  }
  return { x: pts.map((b) => (b.gap ? null : b.edge_value)), y: pts.map((b) => (b.gap ? null : b.row_value)),
    mode: "lines+markers", name: "edge", line: { color: "#111", width: 2 },
    marker: { size: 6, color: "#111", symbol: pts.map((b) => EDGE_SYMBOLS[b.kind] || "circle") },
    text: pts.map((b) => (b.gap ? "" : `${b.kind.replace("_", " ")}${b.constraint ? ": " + b.constraint : ""} ` +
      `at ${b.edge_value.toFixed(2)}°`)), hoverinfo: "text" };
}
function drawAll() {
  drawMeasures();
  drawKnee();
  drawFloquet();
  drawMap("map-pushoff", "pushoff", "push-off");
  drawMap("map-hipk", "hip_k", "hip stiffness");
}

// --- the walker animation ---------------------------------------------------------------------
function lerp(a, b, f) { return [a[0] + (b[0] - a[0]) * f, a[1] + (b[1] - a[1]) * f]; }
function animate(now) {
  requestAnimationFrame(animate);
  const g = S.shown;
  if (!g) return;
  const dt = S.lastFrame == null ? 0 : (now - S.lastFrame) / 1000;
  S.lastFrame = now;
  if (!S.paused) S.simTime += dt * Number($("speed").value);
  const tr = g.trajectory, T = tr.step_time_s, L = tr.step_length_m, n = tr.t_s.length, C = S.colours;
  const steps = Number($("nsteps").value);
  const tt = S.simTime % (steps * T);
  const k = Math.min(steps - 1, Math.floor(tt / T)), ph = tt / T - k;
  const fi = ph * (n - 1), i0 = Math.min(n - 2, Math.floor(fi)), f = fi - i0;
  const at = (name) => lerp(tr[name][i0], tr[name][i0 + 1], f).map((x, j) => (j === 0 ? x + k * L : x));
  const soleAt = (name) => tr[name][i0].map((p, j) => [p[0] + (tr[name][i0 + 1][j][0] - p[0]) * f + k * L,
    p[1] + (tr[name][i0 + 1][j][1] - p[1]) * f]);
  const cv = $("walker"), ctx = cv.getContext("2d"), W = cv.width, H = cv.height;
  const scale = H / 1.25, hip = at("hip"), x0 = hip[0] - W / scale / 2 + 0.1;
  const px = (p) => [(p[0] - x0) * scale, H - 14 - p[1] * scale];
  ctx.clearRect(0, 0, W, H);
  ctx.strokeStyle = "#666"; ctx.lineWidth = 2;
  ctx.beginPath(); ctx.moveTo(0, H - 14); ctx.lineTo(W, H - 14); ctx.stroke();
  ctx.fillStyle = "#444"; ctx.font = "11px sans-serif"; ctx.textAlign = "center";
  for (let xm = Math.floor(x0 * 4) / 4; xm < x0 + W / scale; xm += 0.25) {  // ticks every 0.25 m, numbers every 0.5 m
    const [sx] = px([xm, 0]), labelled = Math.abs(2 * xm - Math.round(2 * xm)) < 1e-6;
    ctx.beginPath(); ctx.moveTo(sx, H - 14); ctx.lineTo(sx, H - (labelled ? 7 : 10)); ctx.stroke();
    if (labelled) ctx.fillText(`${Number(xm.toFixed(1))} m`, sx, H - 1);
  }
  ctx.textAlign = "left";
  // the leg the knee curve follows is the stance leg in even steps, the swing leg in odd ones
  const followed = k % 2 === 0 ? "st" : "sw";
  const chain = (role) => [hip, at(`knee_${role}`), at(`ankle_${role}`)].map(px);
  const leg = (role, colour) => {
    const pts = chain(role);
    ctx.strokeStyle = colour; ctx.lineWidth = 7; ctx.lineCap = "round"; ctx.lineJoin = "round";
    ctx.beginPath(); ctx.moveTo(...pts[0]); ctx.lineTo(...pts[1]); ctx.lineTo(...pts[2]); ctx.stroke();
    const sole = soleAt(`sole_${role}`).map(px);
    ctx.lineWidth = 3; ctx.beginPath(); ctx.moveTo(...pts[2]);
    for (const p of sole) ctx.lineTo(...p);
    ctx.closePath(); ctx.stroke();
  };
  leg("sw", C.swing);
  leg("st", C.stance);
  // the swing leg under the stance leg stays visible where they cross: its centre line drawn on top
  const sw = chain("sw");
  ctx.strokeStyle = C.swing; ctx.lineWidth = 2; ctx.setLineDash([5, 3]);
  ctx.beginPath(); ctx.moveTo(...sw[0]); ctx.lineTo(...sw[1]); ctx.lineTo(...sw[2]); ctx.stroke();
  ctx.setLineDash([]);
  const kf = px(at(`knee_${followed}`));
  ctx.strokeStyle = "#222"; ctx.lineWidth = 2;
  ctx.beginPath(); ctx.arc(kf[0], kf[1], 8, 0, 2 * Math.PI); ctx.stroke();
  const h = px(hip);
  ctx.fillStyle = "#333"; ctx.beginPath(); ctx.arc(h[0], h[1], 9, 0, 2 * Math.PI); ctx.fill();
  const pct = k % 2 === 0 ? 50 * ph : 50 + 50 * ph;
  ctx.fillStyle = "#222"; ctx.font = "13px sans-serif";
  ctx.fillText(`step ${k + 1}/${steps}   the ringed knee at ${pct.toFixed(0)} % of its cycle (${followed === "st" ? "stance" : "swing"})` +
    `${$("solved").dataset.state === "stale" ? "   [last good gait]" : ""}`, 8, 16);
  ctx.fillStyle = C.stance; ctx.fillText("■ stance leg", 8, 34);
  ctx.fillStyle = C.swing; ctx.fillText("■ swing leg", 100, 34);
  ctx.fillStyle = "#222"; ctx.fillText("○ knee of the curve", 186, 34);
  if (now - S.lastCursor > 60) {  // the cursor on the knee curve, ~15 updates/s
    S.lastCursor = now;
    const c = g.cycle, j = Math.min(c.pct.length - 2, Math.floor(pct)), fr = pct - j;
    const y = c.knee_deg[j] + (c.knee_deg[j + 1] - c.knee_deg[j]) * fr;
    if (document.getElementById("knee-plot").data) {
      Plotly.restyle("knee-plot", { x: [[pct]], y: [[y]], "marker.color": pct < 50 ? C.stance : C.swing }, [NOW_TRACE]);
    }
  }
}

async function init() {
  const solved = document.createElement("div");
  solved.id = "solved";
  solved.hidden = true;
  document.body.appendChild(solved);
  try {
    S.meta = await getJSON("/api/meta");
    S.maps = await getJSON("/api/maps");
  } catch (err) { setStatus(`error: ${err.message}`, "error"); return; }
  S.colours = S.meta.colours;
  S.words = S.meta.status_words;
  document.documentElement.style.setProperty("--stance", S.colours.stance);
  document.documentElement.style.setProperty("--swing", S.colours.swing);
  buildSliders();
  buildDownloads();
  updateDownloads();
  initPatient();
  $("crosscheck").addEventListener("click", crossCheck);
  $("pause").addEventListener("click", () => { S.paused = !S.paused; $("pause").textContent = S.paused ? "play" : "pause"; });
  requestSolve();
  requestAnimationFrame(animate);
}
init();
