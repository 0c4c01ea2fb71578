// mjgait explorer: the page's parameters in its URL, and the patient panel (mjgait patient through
// /api/patient). Loaded before app.js; its functions are called from app.js's init and solve.
"use strict";

// --- the page's parameters in its URL (query string), so a view can be shared and reopened ---------
// sliders: crouch, pushoff, hip_k; the patient panel: pt_<its query key>
const PT_FIELDS = [
  ["crouch", "crouch", "°"], ["speed", "speed", "m/s"], ["step_length", "step length", "m"],
  ["height", "height", "m"], ["mass", "mass", "kg"],
];
// levers: only from the URL (pt_levers=hip,pushoff): a link may ask for some levers only
const PT = { query: null, result: null, curve: null, ctl: null, levers: null };

function urlNumber(key) {
  const t = new URLSearchParams(window.location.search).get(key);
  if (t === null || t.trim() === "") return null;
  const x = Number(t);
  return Number.isFinite(x) ? x : null;
}
// a slider's start value: the URL's when it is a number in the slider's range, else the default
function urlSliderValue(s) {
  const x = urlNumber(s.query);
  return x !== null && x >= s.min && x <= s.max ? x : s.default;
}
function writeUrl() {
  const u = new URLSearchParams();
  for (const [k, v] of Object.entries(S.values)) u.set(k, v);
  if (PT.query) for (const [k, v] of new URLSearchParams(PT.query)) u.set(`pt_${k}`, v);
  history.replaceState(null, "", `${window.location.pathname}?${u}`);
  const a = document.getElementById("share-link");
  if (a) { a.href = window.location.href; a.textContent = "link to this view"; }
}

// --- the patient panel ------------------------------------------------------------------------------
function patientQuery() {
  const u = new URLSearchParams();
  for (const [k] of PT_FIELDS) {
    const t = document.getElementById(`pt-${k}`).value.trim();
    if (t !== "") u.set(k, t);
  }
  u.set("engine", document.getElementById("pt-engine").value);
  const target = document.getElementById("pt-target").value.trim();
  if (target) u.set("target", target);
  if (PT.levers) u.set("levers", PT.levers);
  return u.toString();
}
function patientStatus(text, state) {
  const el = document.getElementById("pt-status");
  el.textContent = text;
  el.dataset.state = state;
}
async function readCurve() {  // the chosen file checked (and drawn) at once: a bad file is told before a fit
  const f = document.getElementById("pt-knee").files[0];
  PT.curve = null;
  if (!f) { drawPatientKnee(); return; }
  try {
    PT.curve = await getJSON(`/api/knee-curve?name=${encodeURIComponent(f.name)}`, undefined, { method: "POST", body: f });
    patientStatus(`knee curve ${f.name}: ${PT.curve.column}${PT.curve.flipped ? " (sign flipped)" : ""}`, "ok");
  } catch (err) {
    patientStatus(`error: ${err.message}`, "error");
  }
  drawPatientKnee();
}
async function fitPatient() {
  const q = patientQuery(), f = document.getElementById("pt-knee").files[0];
  if (PT.ctl) PT.ctl.abort();
  const ctl = new AbortController();
  PT.ctl = ctl;
  PT.query = q;
  writeUrl();
  patientStatus("fitting the walker and dosing each lever (about a minute)…", "running");
  let r;
  try {
    r = f ? await getJSON(`/api/patient?${q}&knee_name=${encodeURIComponent(f.name)}`, ctl.signal,
      { method: "POST", body: f })
      : await getJSON(`/api/patient?${q}`, ctl.signal);
  } catch (err) {
    if (err.name !== "AbortError") patientStatus(`error: ${err.message}`, "error");
    return;
  }
  if (PT.query !== q) return;
  PT.result = r;
  drawPatient();
  patientStatus(r.fit.reached ? `fitted in ${fmt(r.fit.solve_time_s, 1)} s${r.cached ? " (cached)" : ""}`
    : `no stable gait reproduces the patient: ${r.failure}`, r.fit.reached ? "done" : "error");
}
function showFittedGait() {  // the fitted gait on the walker, the knee curve and the measures
  const r = PT.result;
  if (!r || !r.gait || !r.gait.trajectory) return;
  S.shown = r.gait;
  S.mujoco = null;
  S.ref = r.reference_curve ? { periodic: true, cycle: r.reference_curve } : null;
  S.last = { g: r.gait, v: { crouch: r.gait.params.crouch_deg, pushoff: r.gait.params.pushoff_Ns,
    hip_k: r.gait.params.hip_k_Nm_per_rad } };
  S.refKey = null;  // the next slider move solves the slider's own reference again
  markShown();
  clearDifference();
  drawAll();
  setStatus(`showing the patient's fitted gait (${r.patient.height_m.toFixed(2)} m, ${r.patient.mass_kg.toFixed(1)} kg)`,
    "ok");
}
const PT_ROWS = [["speed_m_s", "speed", "m/s", 3], ["step_length_m", "step length", "m", 3],
  ["delta_kfs_deg", "swing knee flexion (ΔKFS)", "°", 2], ["peak_knee_flexion_deg", "PKFS", "°", 2],
  ["foot_clearance_mm", "foot clearance", "mm", 2], ["work_J_per_step", "work per step", "J", 3]];
function drawPatient() {
  const r = PT.result, box = document.getElementById("pt-fit");
  const f = r.fit;
  let html = `<p id="pt-fit-line" data-reached="${f.reached}">fit (${r.engine}): push-off <b>${fmt(f.pushoff_Ns, 3)} N s</b>,
    hip spring <b>${fmt(f.hip_k_Nm_per_rad, 3)} N m/rad</b>; residual ${fmt(100 * f.residual.max_relative, 5)} %</p>`;
  if (r.failure) html += `<p class="note stale">${r.failure}</p>`;
  if (r.predicted) {
    html += "<table id=\"pt-predicted\"><thead><tr><th>predicted</th><th>patient</th><th>upright ref</th><th></th></tr></thead><tbody>";
    const ref = r.reference && r.reference.predicted;
    for (const [k, label, u, d] of PT_ROWS) {
      html += `<tr><td>${label}</td><td>${fmt(r.predicted[k], d)}</td><td>${ref ? fmt(ref[k], d) : "–"}</td><td>${u}</td></tr>`;
    }
    html += "</tbody></table>";
  }
  if (r.knee_curve) {
    const k = r.knee_curve;
    html += `<p id="pt-knee-cmp">knee curve ${k.source}: RMS over swing ${fmt(k.rms_swing_deg, 2)}°, peak ${fmt(k.peak_diff_deg, 2)}°,
      timing ${fmt(k.peak_timing_diff_pct, 1)} % cycle (patient − model)</p>`;
  }
  box.innerHTML = html;
  const tb = document.getElementById("pt-interventions").querySelector("tbody");
  const t = r.target;
  document.getElementById("pt-target-line").textContent = t ? `target: ${t.measure} ${fmt(t.value, 2)} ${t.unit} (${t.source})` : "";
  tb.innerHTML = r.interventions.map((iv) => `<tr data-lever="${iv.lever}"><td>${iv.lever}${iv.stop_rule && iv.stop_rule !== "crouch" ? ` (${iv.stop_rule})` : ""}</td>` +
    `<td>${iv.dose >= 0 ? "+" : ""}${fmt(iv.dose, 3)} ${iv.unit}</td><td>${iv.reached ? "yes" : "no"}</td>` +
    `<td>${fmt(iv.delta_kfs_deg, 2)}</td><td>${fmt(iv.foot_clearance_mm, 2)}</td><td>${fmt(iv.speed_m_s, 3)}</td>` +
    `<td>${fmt(iv.work_J_per_step, 3)}</td><td class="reason">${iv.reached ? "" : iv.reason}</td></tr>`).join("");
  document.getElementById("pt-show").disabled = !(r.gait && r.gait.trajectory);
  drawPatientKnee();
  showFittedGait();
}
function drawPatientKnee() {
  const r = PT.result, C = S.colours;
  const tr = (c, name, line) => ({ x: c ? c.pct : [], y: c ? c.knee_deg : [], name, line, visible: c ? true : "legendonly" });
  const patient = r && r.patient_curve ? r.patient_curve : PT.curve;
  Plotly.react("pt-knee-plot", [
    tr(patient, "patient (measured)", { color: "#222", width: 2 }),
    tr(r && r.model_curve, "model (fitted)", { color: C.swing, width: 3 }),
    tr(r && r.reference_curve, "upright reference", { color: "#999", dash: "dash" }),
  ], { title: { text: "patient knee flexion over the gait cycle", font: { size: 13 } }, margin: { l: 45, r: 10, t: 30, b: 36 },
    xaxis: { title: { text: "% gait cycle" }, range: [0, 100] }, yaxis: { title: { text: "knee flexion (°)" } },
    legend: { x: 0.02, y: 0.98, bgcolor: "rgba(255,255,255,0.7)" } }, PLOT_CFG);
}
function initPatient() {
  const box = document.getElementById("pt-inputs"), u = new URLSearchParams(window.location.search);
  box.innerHTML = PT_FIELDS.map(([k, label, unit]) => `<label>${label} (${unit})
    <input type="text" id="pt-${k}" inputmode="decimal" size="6"></label>`).join(" ");
  for (const [k] of PT_FIELDS) if (u.has(`pt_${k}`)) document.getElementById(`pt-${k}`).value = u.get(`pt_${k}`);
  if (u.has("pt_engine")) document.getElementById("pt-engine").value = u.get("pt_engine");
  if (u.has("pt_target")) document.getElementById("pt-target").value = u.get("pt_target");
  if (u.has("pt_levers")) PT.levers = u.get("pt_levers");
  document.getElementById("pt-fit-button").addEventListener("click", fitPatient);
  document.getElementById("pt-show").addEventListener("click", showFittedGait);
  document.getElementById("pt-knee").addEventListener("change", readCurve);
  drawPatientKnee();
  if (u.has("pt_crouch")) fitPatient();  // a shared link reopens its patient view
}
