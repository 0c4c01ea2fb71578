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
const LEG_A = "#1f4fa8", LEG_B = "#e8801a";
const S = {
  meta: null, values: {}, shown: null, ref: null, refKey: null, mujoco: null, edgeKey: null,
  inflight: false, pending: false, paused: false, simTime: 0, lastFrame: null, lastCursor: 0,
};

const $ = (id) => document.getElementById(id);
const get = (obj, key) => key.split(".").reduce((o, k) => (o == null ? o : o[k]), obj);
const fmt = (x, d) => (x == null || Number.isNaN(x) ? "–" : Number(x).toFixed(d));
function query(v) {
  return `crouch=${v.crouch}&pushoff=${v.pushoff}&hip_k=${v.hip_k}`;
}
async function getJSON(url) {
  const r = await fetch(url);
  const body = await r.json();
  if (!r.ok) throw new Error(body.error || `HTTP ${r.status}`);
  return body;
}
function setStatus(text, state) {
  const el = $("status");
  el.textContent = text;
  el.dataset.state = state;
}

// --- sliders ---------------------------------------------------------------------------------
function buildSliders() {
  const box = $("sliders");
  for (const s of S.meta.sliders) {
    S.values[s.query] = s.default;
    const div = document.createElement("div");
    div.className = "slider";
    const label = { crouch_deg: "crouch", pushoff_Ns: "push-off", hip_k_Nm_per_rad: "hip stiffness" }[s.field] || s.field;
    div.innerHTML = `<label for="slider-${s.query}">${label} (${s.unit === "deg" ? "°" : s.unit})</label>
      <input type="range" id="slider-${s.query}" min="${s.min}" max="${s.max}" step="${s.step}" value="${s.default}">
      <input type="number" id="num-${s.query}" min="${s.min}" max="${s.max}" step="${s.step}" value="${s.default}">`;
    box.appendChild(div);
    const range = div.querySelector("input[type=range]"), num = div.querySelector("input[type=number]");
    range.addEventListener("input", () => { num.value = range.value; moved(s.query, range.value); });
    num.addEventListener("change", () => { range.value = num.value; moved(s.query, num.value); });
  }
}
function moved(q, value) {
  S.values[q] = Number(value);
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
  const note = $("gait-note");
  if (g.periodic && g.trajectory) {
    S.shown = g;
    S.mujoco = null;
    note.textContent = g.stable ? "" : `periodic but unstable (${g.reason})`;
    note.className = g.stable ? "note" : "note stale";
    $("measures").classList.remove("stale");
    $("solved").dataset.state = "ok";
  } else {
    const last = S.shown ? ` Showing the last good gait (crouch ${S.shown.params.crouch_deg}°, push-off ` +
      `${S.shown.params.pushoff_Ns} N s, hip k ${S.shown.params.hip_k_Nm_per_rad} N m/rad), marked as stale.` : "";
    note.textContent = `No gait at crouch ${v.crouch}°, push-off ${v.pushoff} N s, hip k ${v.hip_k} N m/rad: ` +
      `${g.status}: ${g.reason}.${last}`;
    note.className = "note stale";
    $("measures").classList.add("stale");
    $("solved").dataset.state = "stale";
  }
  $("solved").dataset.crouch = v.crouch;
  $("solved").dataset.pushoff = v.pushoff;
  $("solved").dataset.hipK = v.hip_k;
  clearDifference();
  drawAll();
  setStatus(`${g.periodic ? "solved" : "no gait"} in ${fmt(g.solve_time_s * 1000, 0)} ms`, g.periodic ? "ok" : "error");
}
async function requestEdge(v) {
  const key = `${v.pushoff}|${v.hip_k}`;
  S.edgeKey = key;
  $("edge").textContent = "range edge: bisecting…";
  try {
    const e = await getJSON(`/api/edge?pushoff=${v.pushoff}&hip_k=${v.hip_k}`);
    if (S.edgeKey !== key) return;
    $("edge").textContent = e.edge_deg == null ? `no stable gait even at crouch 0 (${e.status})`
      : `stable up to ${fmt(e.edge_deg, 1)}° crouch at this push-off and stiffness` +
        (e.status ? ` (beyond: ${e.status})` : "");
    $("edge").dataset.edge = e.edge_deg;
  } catch (err) { $("edge").textContent = `range edge: ${err.message}`; }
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
  $("mj-status").textContent = c.mujoco.periodic ? `MuJoCo: ${c.mujoco.status}, solved in ${fmt(c.mujoco.solve_time_s, 2)} s`
    : `MuJoCo found no gait: ${c.mujoco.status}: ${c.mujoco.reason}`;
  $("mj-status").dataset.state = "done";
  drawKnee();
}

// --- plots -----------------------------------------------------------------------------------
const PLOT_CFG = { displayModeBar: false, responsive: true };
function drawKnee() {
  const g = S.shown;
  if (!g) return;
  const c = g.cycle, m = g;
  const traces = [
    { x: S.ref ? S.ref.cycle.pct : [], y: S.ref ? S.ref.cycle.knee_deg : [], name: "upright (crouch 0)",
      line: { color: "#999", dash: "dash" } },
    { x: c.pct, y: c.knee_deg, name: `analytic, crouch ${g.params.crouch_deg}°`, line: { color: LEG_A, width: 3 } },
    { x: S.mujoco ? S.mujoco.cycle.pct : [], y: S.mujoco ? S.mujoco.cycle.knee_deg : [], name: "mujoco",
      line: { color: "#c0392b", dash: "dot", width: 2 }, visible: S.mujoco ? true : "legendonly" },
    { x: [0], y: [c.knee_deg[0]], name: "now", mode: "markers", marker: { size: 11, color: LEG_A,
      line: { color: "#fff", width: 2 } }, showlegend: false },
  ];
  const crouch = g.params.crouch_deg, pk = m.peak_knee_flexion_deg, pkPct = m.peak_knee_flexion_pct;
  const vline = (x, txt) => ({ type: "line", x0: x, x1: x, yref: "paper", y0: 0, y1: 1, line: { color: "#555", width: 1, dash: "dot" } });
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
  ], {
    title: { text: `ΔKFS: crouch × ${label}`, font: { size: 13 } }, margin: { l: 45, r: 10, t: 30, b: 36 },
    xaxis: { title: { text: "crouch (°)" } }, yaxis: { title: { text: `${label} (${mp.unit})` } }, showlegend: false,
  }, PLOT_CFG);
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
  const tr = g.trajectory, T = tr.step_time_s, L = tr.step_length_m, n = tr.t_s.length;
  const steps = Number($("nsteps").value);
  const tt = S.simTime % (steps * T);
  const k = Math.min(steps - 1, Math.floor(tt / T)), ph = tt / T - k;
  const fi = ph * (n - 1), i0 = Math.min(n - 2, Math.floor(fi)), f = fi - i0;
  const at = (name) => lerp(tr[name][i0], tr[name][i0 + 1], f).map((x, j) => (j === 0 ? x + k * L : x));
  const soleAt = (name) => tr[name][i0].map((p, j) => [p[0] + (tr[name][i0 + 1][j][0] - p[0]) * f + k * L,
    p[1] + (tr[name][i0 + 1][j][1] - p[1]) * f]);
  const cv = $("walker"), ctx = cv.getContext("2d"), W = cv.width, H = cv.height;
  const scale = H / 1.25, hip = at("hip"), x0 = hip[0] - W / scale / 2 + 0.1;
  const px = (p) => [(p[0] - x0) * scale, H - 12 - p[1] * scale];
  ctx.clearRect(0, 0, W, H);
  ctx.strokeStyle = "#666"; ctx.lineWidth = 2;
  ctx.beginPath(); ctx.moveTo(0, H - 12); ctx.lineTo(W, H - 12); ctx.stroke();
  ctx.fillStyle = "#666"; ctx.font = "11px sans-serif";
  for (let xm = Math.floor(x0 * 4) / 4; xm < x0 + W / scale; xm += 0.25) {
    const [sx] = px([xm, 0]), major = Math.abs(xm - Math.round(xm)) < 1e-6;
    ctx.beginPath(); ctx.moveTo(sx, H - 12); ctx.lineTo(sx, H - (major ? 4 : 8)); ctx.stroke();
    if (major) ctx.fillText(`${Math.round(xm)} m`, sx + 3, H - 1);
  }
  // leg A (whose knee the cursor follows) is the stance leg in even steps, the swing leg in odd ones
  const roleA = k % 2 === 0 ? "st" : "sw", roleB = roleA === "st" ? "sw" : "st";
  const leg = (role, colour) => {
    const pts = [hip, at(`knee_${role}`), at(`ankle_${role}`)].map(px);
    ctx.strokeStyle = colour; ctx.lineWidth = 7; ctx.lineCap = "round"; ctx.lineJoin = "round";
    ctx.beginPath(); ctx.moveTo(...pts[0]); ctx.lineTo(...pts[1]); ctx.lineTo(...pts[2]); ctx.stroke();
    const sole = soleAt(`sole_${role}`).map(px);
    ctx.lineWidth = 3; ctx.beginPath(); ctx.moveTo(...pts[2]);
    for (const p of sole) ctx.lineTo(...p);
    ctx.closePath(); ctx.stroke();
  };
  leg(roleB, LEG_B);
  leg(roleA, LEG_A);
  const h = px(hip);
  ctx.fillStyle = "#333"; ctx.beginPath(); ctx.arc(h[0], h[1], 9, 0, 2 * Math.PI); ctx.fill();
  const pct = k % 2 === 0 ? 50 * ph : 50 + 50 * ph;
  ctx.fillStyle = "#222"; ctx.font = "13px sans-serif";
  ctx.fillText(`step ${k + 1}/${steps}   leg A at ${pct.toFixed(0)} % of its cycle (${roleA === "st" ? "stance" : "swing"})` +
    `${$("solved").dataset.state === "stale" ? "   [last good gait]" : ""}`, 8, 16);
  ctx.fillStyle = LEG_A; ctx.fillText("■ leg A (cursor)", 8, 34);
  ctx.fillStyle = LEG_B; ctx.fillText("■ leg B", 120, 34);
  if (now - S.lastCursor > 60) {  // the cursor on the knee curve, ~15 updates/s
    S.lastCursor = now;
    const c = g.cycle, j = Math.min(c.pct.length - 2, Math.floor(pct)), fr = pct - j;
    const y = c.knee_deg[j] + (c.knee_deg[j + 1] - c.knee_deg[j]) * fr;
    if (document.getElementById("knee-plot").data) Plotly.restyle("knee-plot", { x: [[pct]], y: [[y]] }, [3]);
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
  buildSliders();
  $("crosscheck").addEventListener("click", crossCheck);
  $("pause").addEventListener("click", () => { S.paused = !S.paused; $("pause").textContent = S.paused ? "play" : "pause"; });
  requestSolve();
  requestAnimationFrame(animate);
}
init();
