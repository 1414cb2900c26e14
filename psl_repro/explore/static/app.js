// psl_repro explorer: one trial (or two, compare) step by step, from the explore server's JSON.
// Vanilla JavaScript on canvas, no build step (docs/explore.md). Names follow the paper:
// responsibility λ, prediction error δ, confidence γ (Section 4.3); overt and covert (Section 7).
"use strict";

const S = {               // page state
  meta: null, trials: [], demos: [], tab: "trials",
  views: [null, null],    // [a, b]: {kind, id, d (server JSON), n}
  compare: false, k: 0,   // k: the shared step (time = k * dt)
  playing: false, pinned: false, lastOpenMs: null,
};
const $ = (id) => document.getElementById(id);
const CONTEXT_COLORS = ["#E69F00", "#56B4E9", "#009E73", "#CC79A7", "#D55E00", "#0072B2", "#F0E442", "#999999"];
const MODE_COLOR = { overt: "#333333", covert: "#CC79A7", demo: "#0072B2" };
const END_SHORT = { step_limit: "limit", no_prediction: "no pred." };
const OUTCOME_SHORT = { correct: "correct", wrong_goal: "other", failed: "failed" };
const PANELS = [
  { key: "lam", label: "λ responsibility per context (Section 4.3; 0 to 1)", signal: true },
  { key: "delta", label: "δ prediction error per context (eq. 14; 0: predicted exactly, 1: not at all)", signal: true },
  { key: "gamma", label: "γ confidence per context (eq. 15; 0 to 1)", signal: true },
  { key: "matching", label: "matching hypotheses (count; grey: the fallback drove)" },
  { key: "commands", label: "commands: u_lin in m/s (black), u_ang in rad/s (red)" },
];
const PL = 40, PR = 6;    // time panels' left margin (value axis) and right margin, px
const LOGS = [];          // /api/logs: the logs given to explore (--db A --db B)
const api = (v, what) => (v && v.log ? `/api/log/${v.log}/` : "/api/") + what;

function ctxColor(c) { const i = S.meta.contexts.indexOf(c); return CONTEXT_COLORS[(i < 0 ? 0 : i) % CONTEXT_COLORS.length]; }
function fmt(v, d = 2) { return v === null || v === undefined ? "–" : Number(v).toFixed(d); }

// ramp(f), planTransform, drawPlanOn: plan.js (shared with the rating page)

async function getJSON(url) {
  const r = await fetch(url);
  const body = await r.json();
  if (!r.ok) throw new Error(body.error || `${url}: HTTP ${r.status}`);
  return body;
}

// ---------------------------------------------------------------- list
function rowsOf(cols) {
  const keys = Object.keys(cols), n = keys.length ? cols[keys[0]].length : 0, out = [];
  for (let i = 0; i < n; i++) { const o = {}; for (const k of keys) o[k] = cols[k][i]; out.push(o); }
  return out;
}

function fillSelect(id, values, label) {
  const sel = $(id);
  for (const v of [...new Set(values.filter((v) => v !== null && v !== undefined))].sort()) {
    const o = document.createElement("option"); o.value = v; o.textContent = label ? label(v) : v; sel.appendChild(o);
  }
}

function setupFilters() {
  const t = S.trials;
  fillSelect("f-condition", t.map((r) => r.condition));
  fillSelect("f-outcome", t.map((r) => r.outcome), (v) => "path: " + v);
  fillSelect("f-place", t.map((r) => r.place_outcome), (v) => "place: " + v);
  fillSelect("f-sensory", t.map((r) => r.sensory_outcome), (v) => "sensory: " + v);
  fillSelect("f-end", t.map((r) => r.end_reason), (v) => "end: " + v);
  fillSelect("f-lambda", t.map((r) => r.lambda_mode), (v) => "λ " + v);
  for (const id of ["f-condition", "f-mode", "f-outcome", "f-place", "f-sensory", "f-end", "f-lambda", "f-sort"])
    $(id).addEventListener("change", renderList);
}

function renderList() {
  const head = document.querySelector("#list thead"), body = document.querySelector("#list tbody");
  const trials = S.tab !== "demos";
  for (const el of document.querySelectorAll("#filters select")) el.disabled = !trials;
  let rows, cols;
  const lg = S.listLog || 0;
  if (trials) {
    const f = { condition: $("f-condition").value, mode: $("f-mode").value, outcome: $("f-outcome").value,
      place_outcome: $("f-place").value, sensory_outcome: $("f-sensory").value, end_reason: $("f-end").value,
      lambda_mode: $("f-lambda").value };
    rows = (lg ? S.trialsB : S.trials).filter((r) => Object.entries(f).every(([k, v]) => !v || String(r[k]) === v));
    const key = $("f-sort").value;
    rows.sort((a, b) => (a[key] ?? Infinity) - (b[key] ?? Infinity) || a.trial_id - b.trial_id);
    cols = [["trial_id", "id"], ["condition", "condition"], ["mode", "mode"], ["repetition", "rep"],
      ["outcome", "path"], ["place_outcome", "place"], ["sensory_outcome", "sensory"], ["n_steps", "steps"],
      ["end_reason", "end"]];
  } else {
    rows = S.demos;
    cols = [["demo_id", "id"], ["behavior", "behaviour"], ["context", "context"], ["n_steps", "steps"],
      ["duration_s", "s"], ["origin", "origin"]];
  }
  head.innerHTML = "<tr>" + cols.map(([, h]) => `<th>${h}</th>`).join("") + "</tr>";
  const frag = document.createDocumentFragment();
  for (const r of rows) {
    const tr = document.createElement("tr");
    const id = trials ? r.trial_id : r.demo_id;
    tr.dataset.kind = trials ? "trial" : "demo"; tr.dataset.id = id; tr.dataset.log = trials ? lg : 0;
    tr.id = `row-${trials && lg ? "b-" : ""}${tr.dataset.kind}-${id}`;
    for (const [k] of cols) {
      const td = document.createElement("td"); let v = r[k];
      if (k.endsWith("outcome") && v) { td.className = "o-" + v; v = OUTCOME_SHORT[v] || v; }
      if (k === "duration_s") v = fmt(v, 1);
      if (k === "end_reason" && v) { td.title = v; v = END_SHORT[v] || v; }
      td.textContent = v ?? "–"; tr.appendChild(td);
    }
    frag.appendChild(tr);
  }
  body.replaceChildren(frag);
  $("list-count").textContent = `${rows.length} shown`;
  markSelected();
}

function markSelected() {
  for (const tr of document.querySelectorAll("#list tr.selected, #list tr.selected2")) tr.classList.remove("selected", "selected2");
  S.views.forEach((v, i) => { if (v) { const tr = $(`row-${v.log ? "b-" : ""}${v.kind}-${v.id}`); if (tr) tr.classList.add(i ? "selected2" : "selected"); } });
  $("overview").disabled = !(S.tab === "trials" && $("f-condition").value);
}

// ---------------------------------------------------------------- opening a trial
async function openView(slot, kind, id, step, log = 0) {
  const t0 = performance.now();
  let d;
  try { d = await getJSON(api({ log }, `${kind}/${id}`)); }
  catch (e) { showError(e.message); return; }
  const t1 = performance.now();
  S.overview = null;
  const v = { kind, id, d, n: d.n, slot, log };
  prepare(v);
  const t2 = performance.now();
  S.views[slot] = v;
  if (slot === 0 && !S.compare) S.views[1] = null;
  layout();
  if (step !== undefined) S.k = Math.max(0, step);
  else if (slot === 0) S.k = 0;
  setStep(S.k);
  markSelected();
  const t3 = performance.now();
  await new Promise((r) => requestAnimationFrame(() => r()));
  S.lastOpenMs = performance.now() - t0;
  // where the time went (read by bench explore): fetch and parse, unpack, draw, until the next frame
  document.body.dataset.openParts = [t1 - t0, t2 - t1, t3 - t2, performance.now() - t3].map((x) => x.toFixed(1)).join(",");
  $("export-png").disabled = false;
  document.body.dataset.opened = `${kind}:${id}`;
  document.body.dataset.openMs = S.lastOpenMs.toFixed(1);
}

function unpack(b64) {
  // base64 little-endian float32 (explore/data.py packed); NaN stands for NULL
  const bin = atob(b64), u8 = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) u8[i] = bin.charCodeAt(i);
  return new Float32Array(u8.buffer);
}
const nullable = (a) => Array.from(a, (x) => (Number.isNaN(x) ? null : x));

function prepare(v) {
  // per-step columns and signals arrive packed (docs/explore.md, "Wire format")
  const raw = v.d.steps, st = {};
  for (const [k, b64] of Object.entries(raw)) st[k] = nullable(unpack(b64));
  v.d.steps = st; v.d.laser = unpack(v.d.laser);
  const n = v.n;
  v.t = st.t; v.covert = v.kind === "trial" && v.d.row.mode === "covert";
  v.mode = v.kind === "demo" ? "demo" : v.d.row.mode;
  v.sig = {};
  for (const [c, s] of Object.entries(v.d.signals))
    v.sig[c] = { lam: nullable(unpack(s.lam)), delta: nullable(unpack(s.delta)), gamma: nullable(unpack(s.gamma)) };
  // the imagined pose of each step comes from the server (explore/data.py imagined_poses):
  // row t-1's place and the demonstration's heading there; step 0 is the true start pose
  v.imag = [];
  for (let k = 0; k < n; k++)
    v.imag.push(v.kind === "trial" && st.imag_x[k] !== null ? [st.imag_x[k], st.imag_y[k], st.imag_theta[k]] : null);
}

function showError(msg) {
  const el = document.createElement("div"); el.className = "error"; el.textContent = msg;
  $("columns").replaceChildren(el); $("controls").hidden = true;
}

// ---------------------------------------------------------------- layout and drawing
function layout() {
  const cols = $("columns"); cols.replaceChildren();
  $("empty-note").hidden = !!S.views[0]; $("controls").hidden = !S.views[0];
  $("overview-pane").hidden = true; $("ratings-pane").hidden = true;
  S.views.forEach((v, i) => {
    if (!v) return;
    const col = document.createElement("div"); col.className = "col"; col.id = `col-${i}`;
    const r = v.d.row;
    const title = v.kind === "trial"
      ? `trial ${v.id}: ${r.condition}, ${r.mode}, repetition ${r.repetition} — path ${r.outcome}` +
        `${r.goal_time_s !== null ? " (" + fmt(r.goal_time_s) + " s)" : ""}, place ${r.place_outcome ?? "–"}` +
        `, sensory ${r.sensory_outcome ?? "–"}; ended by ${r.end_reason}`
      : `demonstration ${v.id}: ${r.behavior} (context ${r.context}), ${fmt(r.duration_s, 1)} s`;
    const logName = LOGS.length > 1 ? `<span class="log-tag">log ${v.log ? "B" : "A"}: ${LOGS[v.log].name}</span> ` : "";
    col.innerHTML = `<h3>${logName}${title}</h3>` + (v.kind === "trial" ? rerunLine(v, i) : "") +
      `<div class="step-label" id="step-label-${i}"></div>` +
      `<div class="maprow"><canvas class="map" id="map-${i}"></canvas><div class="legend side" id="legend-${i}"></div></div>`;
    cols.appendChild(col);
    v.mapCanvas = col.querySelector("canvas.map");
    v.panels = [];
    for (const p of PANELS) {
      if (p.signal && v.kind !== "trial") continue;
      if (p.key === "matching" && v.kind !== "trial") continue;
      const lab = document.createElement("div"); lab.className = "legend"; lab.textContent = p.label;
      const cv = document.createElement("canvas"); cv.className = "panel"; cv.dataset.panel = p.key;
      col.appendChild(lab); col.appendChild(cv);
      v.panels.push({ p, cv });
      cv.addEventListener("mousemove", (e) => hover(v, cv, e, false));
      cv.addEventListener("click", (e) => hover(v, cv, e, true));
      cv.addEventListener("mouseleave", () => { if (!S.pinned) $("hover-info").style.display = "none"; });
    }
    if (v.panels.length) {
      v.axis = document.createElement("canvas"); v.axis.className = "axis"; v.axis.id = `axis-${i}`; col.appendChild(v.axis);
    }
    legend(v, i);
  });
  const n = maxSteps();
  $("slider").max = Math.max(0, n - 1);
  // the step lines as they will read, so that the map is sized around them
  S.views.forEach((v, i) => { if (v) stepLabel(v, i, Math.min(S.k, v.n - 1)); });
  drawStatic();
}

function rerunCommand(v) {
  const db = LOGS.length ? LOGS[v.log].db : "LOG";
  return `python -m psl_repro trial --db ${/[\s'"]/.test(db) ? "'" + db.replace(/'/g, "'\\''") + "'" : db} --trial-id ${v.id}`;
}

function rerunLine(v, i) {
  // the seed, a command that reruns the trial, and its steps as CSV
  const csv = api(v, `trial/${v.id}/steps.csv`);
  return `<div class="rerun">seed <code id="seed-${i}">${v.d.row.seed}</code> · rerun: <code id="rerun-${i}">${rerunCommand(v)}</code>` +
    ` <button class="copy" data-col="${i}" title="copy the command">copy</button>` +
    ` · <a id="csv-${i}" href="${csv}" download="trial-${v.id}-steps.csv">steps as CSV</a></div>`;
}

function legend(v, i) {
  const items = [];
  const path = v.mode === "overt" ? "true path" : v.mode === "covert" ? "dead-reckoned path" : "demonstrated path";
  items.push(`<span><i style="background:${MODE_COLOR[v.mode]}"></i>${path}</span>`);
  if (v.kind === "trial") items.push(`<span><i style="background:linear-gradient(90deg,${ramp(0)},${ramp(0.5)},${ramp(1)})"></i>imagined places (by time)</span>`);
  items.push(`<span><i style="background:#d62728"></i>${v.covert ? "imagined scan at the imagined place" : "scan"} (20 sectors)</span>`);
  if (v.kind === "trial") for (const c of S.meta.contexts) items.push(`<span><i style="background:${ctxColor(c)}"></i>${c}</span>`);
  $(`legend-${i}`).innerHTML = items.join("");
}

function maxSteps() { return Math.max(1, ...S.views.filter(Boolean).map((v) => v.n)); }

function sizeCanvas(cv, cssH) {
  const dpr = window.devicePixelRatio || 1, w = Math.max(200, parseFloat(cv.style.width) || cv.clientWidth || cv.parentNode.clientWidth || 400);
  cv.style.height = cssH + "px"; cv.width = Math.round(w * dpr); cv.height = Math.round(cssH * dpr);
  const ctx = cv.getContext("2d"); ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  return { ctx, w, h: cssH };
}

function mapTransform(w) { return planTransform(S.meta.plan, w); }

function offscreen(cv) {
  const o = document.createElement("canvas"); o.width = cv.width; o.height = cv.height; return o;
}

function panelHeight(key) { return (S.compare ? 42 : 54) + (key === "matching" ? 6 : 0); }

function drawStatic(shrink = 0, tries = 3) {
  const T = maxSteps();
  for (const v of S.views) {
    if (!v) continue;
    // map background: rooms, furniture, walls, goal circles, the path and the imagined-place track
    // as wide as the column, but no taller than about half the window, so the time panels stay in view
    const [bx0, by0, bx1, by1] = S.meta.plan.bounds, aspect = (bx1 - bx0 + 0.8) / (by1 - by0 + 0.8);
    // as tall as leaves the time panels (and the commands, last) in the window, compare mode included
    const views = $("views"), top = v.mapCanvas.getBoundingClientRect().top - views.getBoundingClientRect().top + views.scrollTop;
    const below = v.panels.reduce((a, pn) => a + panelHeight(pn.p.key) + 22, 0) + 30 + 60;
    const avail = views.clientHeight - top - below;
    const mapH = Math.max(150, Math.min(window.innerHeight * 0.55, Math.min(avail, window.innerHeight * 0.55) - shrink));
    // the legend sits beside the map (130 px) so that the map gets the height
    const w = Math.min((v.mapCanvas.parentNode.clientWidth || 500) - 138, mapH * aspect);
    const tr = mapTransform(w);
    v.mapCanvas.style.width = Math.round(w) + "px";
    const { ctx } = sizeCanvas(v.mapCanvas, Math.round(tr.h));
    v.tr = tr;
    drawPlan(ctx, tr);
    const st = v.d.steps;
    ctx.strokeStyle = MODE_COLOR[v.mode]; ctx.lineWidth = 1.6; ctx.setLineDash(v.covert ? [5, 3] : []);
    ctx.beginPath(); st.x.forEach((x, k) => (k ? ctx.lineTo(tr.X(x), tr.Y(st.y[k])) : ctx.moveTo(tr.X(x), tr.Y(st.y[k])))); ctx.stroke();
    ctx.setLineDash([]);
    if (v.kind === "trial") {
      for (let k = 0; k < v.n; k++) {
        const px = st.place_x[k]; if (px === null) continue;
        ctx.fillStyle = ramp(k / Math.max(1, v.n - 1));
        ctx.fillRect(tr.X(px) - 1.5, tr.Y(st.place_y[k]) - 1.5, 3, 3);
      }
    }
    v.mapBg = offscreen(v.mapCanvas); v.mapBg.getContext("2d").drawImage(v.mapCanvas, 0, 0);
    // time panels on one axis: 0 .. the longest view's duration
    for (const pn of v.panels) {
      const { ctx: c, w: pw, h } = sizeCanvas(pn.cv, panelHeight(pn.p.key));
      pn.w = pw; pn.h = h; pn.T = T;
      drawPanel(c, v, pn.p.key, pw, h, T);
      pn.bg = offscreen(pn.cv); pn.bg.getContext("2d").drawImage(pn.cv, 0, 0);
    }
    if (v.axis) { const { ctx: c, w: aw } = sizeCanvas(v.axis, 26); drawTimeAxis(c, aw, T); }
  }
  // what the estimate above missed or overcounted (titles that wrap, legends): the map gives or takes it
  const views = $("views"), cols = [...document.querySelectorAll("#columns .col")];
  const over = cols.length ? Math.max(...cols.map((c) => c.getBoundingClientRect().bottom)) - views.getBoundingClientRect().bottom : 0;
  if (tries > 1 && (over > 2 || over < -12)) drawStatic(shrink + over + 6, tries - 1);
}

function drawPlan(ctx, tr) { drawPlanOn(ctx, tr, S.meta.plan); }

function series(v, key) {
  // [[values, colour], ...] of a panel
  const st = v.d.steps;
  if (key === "matching") return [[st.n_matching, "#333"]];
  if (key === "commands") return [[st.u_lin, "#111"], [st.u_ang, "#d62728"]];
  return Object.keys(v.sig).map((c) => [v.sig[c][key], ctxColor(c)]);
}

function drawTimeAxis(ctx, w, T) {
  // the panels' shared time axis: ticks in seconds, 0 .. the longest view's end
  const dt = S.meta.dt, end = (T - 1) * dt, X = (t) => PL + (t / Math.max(dt, end)) * (w - PL - PR);
  const step = [1, 2, 5, 10, 20, 50, 100].find((s) => end / s <= 10) || 100;
  ctx.fillStyle = "#fff"; ctx.fillRect(0, 0, w, 26);
  ctx.strokeStyle = "#777"; ctx.fillStyle = "#444"; ctx.font = "10px system-ui"; ctx.textAlign = "center"; ctx.lineWidth = 1;
  ctx.beginPath(); ctx.moveTo(PL, 1); ctx.lineTo(w - PR, 1);
  for (let t = 0; t <= end + 1e-9; t += step) { ctx.moveTo(X(t), 1); ctx.lineTo(X(t), 5); }
  ctx.stroke();
  for (let t = 0; t <= end + 1e-9; t += step) ctx.fillText(String(t), X(t), 15);
  ctx.textAlign = "left"; ctx.fillText("t in s", 2, 24);
}

function drawPanel(ctx, v, key, w, h, T) {
  const dt = S.meta.dt, L = PL, R = PR, top = 3, bot = 3;
  ctx.fillStyle = "#fff"; ctx.fillRect(0, 0, w, h);
  const ser = series(v, key);
  let lo = Infinity, hi = -Infinity;
  for (const [a] of ser) for (const x of a) if (x !== null) { lo = Math.min(lo, x); hi = Math.max(hi, x); }
  if (!isFinite(lo)) { lo = 0; hi = 1; }
  if (key === "lam" || key === "gamma") { lo = Math.min(0, lo); hi = Math.max(1, hi); }
  if (key === "matching" || key === "delta") lo = Math.min(0, lo);
  if (hi - lo < 1e-9) hi = lo + 1;
  const X = (k) => L + (k / Math.max(1, T - 1)) * (w - L - R), Y = (y) => top + (1 - (y - lo) / (hi - lo)) * (h - top - bot);
  if (key === "matching" && v.kind === "trial") {
    ctx.fillStyle = "#e0e0e0";
    v.d.steps.fallback.forEach((f, k) => { if (f) ctx.fillRect(X(k), top, Math.max(1, X(k + 1) - X(k)), h - top - bot); });
  }
  if (key === "commands") { ctx.strokeStyle = "#ddd"; ctx.beginPath(); ctx.moveTo(L, Y(0)); ctx.lineTo(w - R, Y(0)); ctx.stroke(); }
  for (const [a, col] of ser) {
    ctx.strokeStyle = col; ctx.lineWidth = 1.2; ctx.beginPath(); let on = false;
    a.forEach((y, k) => { if (y === null) { on = false; return; } if (on) ctx.lineTo(X(k), Y(y)); else { ctx.moveTo(X(k), Y(y)); on = true; } });
    ctx.stroke();
  }
  // value axis on the left: its range, in the panel's units (the label above names them)
  ctx.strokeStyle = "#999"; ctx.lineWidth = 1; ctx.beginPath(); ctx.moveTo(L - 0.5, top); ctx.lineTo(L - 0.5, h - bot); ctx.stroke();
  ctx.fillStyle = "#555"; ctx.font = "10px system-ui"; ctx.textAlign = "right";
  const d = key === "matching" ? 0 : 2;
  ctx.fillText(fmt(hi, d), L - 3, top + 8); ctx.fillText(fmt(lo, d), L - 3, h - bot - 1);
  const unit = { commands: "m/s, rad/s", matching: "count" }[key];
  if (unit) { ctx.textAlign = "left"; ctx.fillStyle = "#888"; ctx.fillText(unit, L + 3, top + 8); }
}

function drawRobot(ctx, tr, pose, color, fill) {
  const [x, y, th] = pose, X = tr.X(x), Y = tr.Y(y), r = 0.3 * tr.s;
  ctx.beginPath(); ctx.arc(X, Y, r, 0, 2 * Math.PI);
  if (fill) { ctx.fillStyle = color; ctx.globalAlpha = 0.85; ctx.fill(); ctx.globalAlpha = 1; }
  ctx.strokeStyle = fill ? "#000" : color; ctx.lineWidth = 1.5; ctx.stroke();
  ctx.beginPath(); ctx.moveTo(X, Y); ctx.lineTo(tr.X(x + 0.45 * Math.cos(th)), tr.Y(y + 0.45 * Math.sin(th))); ctx.strokeStyle = "#000"; ctx.stroke();
}

function drawScan(ctx, tr, pose, laser, k) {
  const [x, y, th] = pose, C = S.meta.sector_centres, n = C.length;
  ctx.strokeStyle = "rgba(214,39,40,0.75)"; ctx.lineWidth = 1;
  ctx.beginPath();
  for (let i = 0; i < n; i++) {
    const r = Math.min(laser[k * n + i], S.meta.laser_range), a = th + C[i];
    ctx.moveTo(tr.X(x), tr.Y(y)); ctx.lineTo(tr.X(x + r * Math.cos(a)), tr.Y(y + r * Math.sin(a)));
  }
  ctx.stroke();
}

function setStep(k) {
  const T = maxSteps();
  S.k = Math.max(0, Math.min(T - 1, Math.round(k)));
  $("slider").value = S.k;
  $("time-label").textContent = `t = ${(S.k * S.meta.dt).toFixed(2)} s of ${((T - 1) * S.meta.dt).toFixed(2)} s`;
  S.views.forEach((v, i) => { if (v) drawStep(v, i); });
  writeHash();
}

function stepLabel(v, i, k) {
  const st = v.d.steps;
  let extra = "";
  if (v.kind === "trial") {
    const src = st.source_demo_id[k];
    extra = ` · matching ${st.n_matching[k]}${st.fallback[k] ? " · fallback" : ""}` +
      (src !== null ? ` · drawn hypothesis ${st.hypothesis_id[k]} (length ${st.hypothesis_length[k]}) from demo ${src} step ${st.source_step[k]}` : "");
  }
  $(`step-label-${i}`).textContent = `step ${k} / ${v.n - 1} · t = ${fmt(st.t[k])} s · u_lin ${fmt(st.u_lin[k])} · u_ang ${fmt(st.u_ang[k])}${extra}`;
}

function drawStep(v, i) {
  const k = Math.min(S.k, v.n - 1), st = v.d.steps, tr = v.tr;
  const ctx = v.mapCanvas.getContext("2d"), dpr = window.devicePixelRatio || 1;
  ctx.save(); ctx.setTransform(1, 0, 0, 1, 0, 0); ctx.drawImage(v.mapBg, 0, 0); ctx.restore();
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  const pose = [st.x[k], st.y[k], st.theta[k]];
  let drawn = pose;
  if (v.covert) {
    // covert: the dead-reckoned pose (outline), and the imagined robot with its imagined scan at the imagined place
    drawRobot(ctx, tr, pose, MODE_COLOR.covert, false);
    const im = v.imag[k];
    if (im) { drawScan(ctx, tr, im, v.d.laser, k); drawRobot(ctx, tr, im, ramp(k / Math.max(1, v.n - 1)), true); drawn = im; }
  } else {
    drawScan(ctx, tr, pose, v.d.laser, k);
    drawRobot(ctx, tr, pose, MODE_COLOR[v.mode], true);
    const im = v.imag[k];
    if (im) { ctx.beginPath(); ctx.arc(tr.X(im[0]), tr.Y(im[1]), 4, 0, 2 * Math.PI); ctx.fillStyle = ramp(k / Math.max(1, v.n - 1)); ctx.fill(); }
  }
  v.mapCanvas.dataset.pose = drawn.map((a) => Number(a).toFixed(3)).join(",");
  v.mapCanvas.dataset.step = k;
  stepLabel(v, i, k);
  for (const pn of v.panels) {
    const c = pn.cv.getContext("2d");
    c.save(); c.setTransform(1, 0, 0, 1, 0, 0); c.drawImage(pn.bg, 0, 0); c.restore();
    const x = PL + (S.k / Math.max(1, pn.T - 1)) * (pn.w - PL - PR);
    c.strokeStyle = "#0072B2"; c.lineWidth = 1; c.beginPath(); c.moveTo(x, 0); c.lineTo(x, pn.h); c.stroke();
  }
}

// ---------------------------------------------------------------- provenance on hover
function hover(v, cv, e, click) {
  const r = cv.getBoundingClientRect(), pn = v.panels.find((p) => p.cv === cv);
  const k = Math.round(((e.clientX - r.left - PL) / Math.max(1, r.width - PL - PR)) * (pn.T - 1));
  const kk = Math.max(0, Math.min(v.n - 1, k)), st = v.d.steps, box = $("hover-info");
  if (click) { setStep(k); S.pinned = true; }
  else if (S.pinned) return;
  let html = `step ${kk}, t = ${fmt(st.t[kk])} s`;
  if (v.kind === "trial") {
    html += `<br>matching hypotheses: ${st.n_matching[kk]}${st.fallback[kk] ? " (fallback drove)" : ""}`;
    for (const c of Object.keys(v.sig)) html += `<br>${c}: λ ${fmt(v.sig[c].lam[kk])} δ ${fmt(v.sig[c].delta[kk], 3)} γ ${fmt(v.sig[c].gamma[kk], 3)}`;
    const src = st.source_demo_id[kk];
    html += src === null ? "<br>no hypothesis drove this step"
      : `<br>drawn hypothesis ${st.hypothesis_id[kk]} (length ${st.hypothesis_length[kk]}): target recorded at ` +
        `<a id="prov-link" data-demo="${src}" data-step="${st.source_step[kk]}">demo ${src} step ${st.source_step[kk]}</a>` +
        (click ? "" : " (click to pin)");
  }
  box.innerHTML = html; box.style.display = "block";
  box.style.left = Math.max(0, Math.min(window.innerWidth - box.offsetWidth - 4, e.clientX + 12)) + "px";
  box.style.top = Math.max(0, Math.min(window.innerHeight - box.offsetHeight - 4, e.clientY + 12)) + "px";
  const a = $("prov-link");
  if (a) a.addEventListener("click", () => { S.pinned = false; box.style.display = "none"; S.compare = false; $("compare-toggle").checked = false; openView(0, "demo", +a.dataset.demo, +a.dataset.step); });
}

// ---------------------------------------------------------------- URL, keys, play
function writeHash() {
  const a = S.views[0], b = S.views[1];
  if (!a) return;
  let h = `#a=${a.kind}:${a.id}&step=${S.k}`;
  if (b) h += `&b=${b.kind}:${b.id}` + (b.log ? `&blog=${b.log}` : "");
  if (location.hash !== h) history.replaceState(null, "", h);
}

async function readHash() {
  const p = new URLSearchParams(location.hash.slice(1));
  const parse = (s) => { const m = /^(trial|demo):(-?\d+)$/.exec(s || ""); return m ? [m[1], +m[2]] : null; };
  const a = parse(p.get("a")), b = parse(p.get("b")), step = +(p.get("step") || 0);
  if (!a) return;
  S.compare = !!b; $("compare-toggle").checked = S.compare;
  await openView(0, a[0], a[1], step);
  if (b) await openView(1, b[0], b[1], step, LOGS.length > 1 && p.get("blog") === "1" ? 1 : 0);
}

function partner(v) {
  // compare: the same condition and repetition in the other mode (Figures 10 and 11), or with a
  // second log chosen, the same condition, mode and repetition there (two seeds, PSL against kNN)
  if (!v || v.kind !== "trial") return null;
  const r = v.d.row, other = +$("compare-log").value;
  if (other) {  // the other log than the first view's
    const log = v.log ? 0 : 1;
    const t = (log ? S.trialsB : S.trials).find((t) => t.condition === r.condition && t.repetition === r.repetition && t.mode === r.mode);
    return t ? { ...t, log } : null;
  }
  const t = (v.log ? S.trialsB : S.trials).find((t) => t.condition === r.condition && t.repetition === r.repetition && t.mode !== r.mode);
  return t ? { ...t, log: v.log } : null;
}

function togglePlay(on) {
  S.playing = on === undefined ? !S.playing : on;
  $("play").textContent = S.playing ? "❚❚" : "▶";
  if (!S.playing) return;
  const t0 = performance.now(), k0 = S.k >= maxSteps() - 1 ? 0 : S.k;
  const tick = (now) => {
    if (!S.playing) return;
    const k = k0 + ((now - t0) / 1000) * (+$("speed").value) / S.meta.dt;
    if (k >= maxSteps() - 1) { setStep(maxSteps() - 1); togglePlay(false); return; }
    if (Math.round(k) !== S.k) setStep(k);
    requestAnimationFrame(tick);
  };
  requestAnimationFrame(tick);
}

function keys(e) {
  if (!S.views[0]) return;
  const tag = document.activeElement && document.activeElement.tagName;
  if (tag === "SELECT" || (tag === "INPUT" && document.activeElement.type !== "checkbox")) return;  // the slider steps itself
  const big = e.shiftKey ? 10 : 1;
  if (e.key === "ArrowRight") { togglePlay(false); setStep(S.k + big); }
  else if (e.key === "ArrowLeft") { togglePlay(false); setStep(S.k - big); }
  else if (e.key === "Home") setStep(0);
  else if (e.key === "End") setStep(maxSteps() - 1);
  else if (e.key === " ") togglePlay();
  else if (e.key === "Escape") { S.pinned = false; $("hover-info").style.display = "none"; }
  else return;
  e.preventDefault();
}

// ---------------------------------------------------------------- the workbench: tabs, search, overview, export, two logs
function setTab(tab) {
  S.tab = tab;
  for (const t of ["trials", "demos", "ratings"]) $(`tab-${t}`).classList.toggle("active", t === tab);
  $("ratings-pane").hidden = tab !== "ratings";
  if (tab === "ratings") { showRatings(); return; }
  renderList();
}

function cell(v) { return v === null || v === undefined ? "–" : typeof v === "number" ? (Number.isInteger(v) ? String(v) : v.toFixed(2)) : String(v); }

function tableHtml(rows, cols) {
  const esc = (x) => String(x).replace(/[&<>]/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;" }[c]));
  return "<table><thead><tr>" + cols.map((c) => `<th>${esc(c)}</th>`).join("") + "</tr></thead><tbody>" +
    rows.map((r) => "<tr>" + cols.map((c) => `<td>${esc(cell(r[c]))}</td>`).join("") + "</tr>").join("") + "</tbody></table>";
}

async function showRatings() {
  const pane = $("ratings-pane");
  $("columns").replaceChildren(); $("controls").hidden = true; $("empty-note").hidden = true; $("overview-pane").hidden = true;
  let d;
  try { d = await getJSON("/api/ratings"); } catch (e) { pane.textContent = e.message; return; }
  if (!d.available) {
    pane.innerHTML = `<h3>Ratings by eye</h3><p>Nobody has rated this log's covert runs yet (no ${d.file}). ` +
      "Each rater starts their own page with <code>python -m psl_repro explore --db LOG --rate NAME</code> (docs/explore.md, Rating).</p>";
    return;
  }
  const k = d.kappa.map((r) => ({ ...r, "κ (95 % interval)": r["κ"] === null ? "–" : `${r["κ"].toFixed(2)}` +
    (r["κ lo"] === null ? "" : ` (${r["κ lo"].toFixed(2)} to ${r["κ hi"].toFixed(2)})`) }));
  pane.innerHTML = `<h3>Ratings by eye: ${d.raters.join(", ")} on ${d.deck} covert runs</h3>` +
    "<ul>" + d.describe.map((x) => `<li>${x}</li>`).join("") + "</ul>" +
    "<h4>Outcome split per rater, beside the paper's (Section 7)</h4>" +
    tableHtml(d.split, Object.keys(d.split[0] || {})) +
    `<h4 id="kappa-title">Agreement: Cohen's κ</h4>` +
    `<div id="kappa-table">${tableHtml(k, ["round", "a", "b", "runs", "agree", "κ (95 % interval)", "scale"])}</div>`;
  document.body.dataset.ratings = "shown";
}

function searchId(e) {
  if (e.key !== "Enter") return;
  const id = parseInt($("f-id").value, 10), lg = S.listLog || 0;
  const t = Number.isFinite(id) && (lg ? S.trialsB : S.trials).find((r) => r.trial_id === id);
  if (!t) { $("list-count").textContent = `no trial ${$("f-id").value}`; return; }
  if (S.tab !== "trials") setTab("trials");
  const tr = $(`row-${lg ? "b-" : ""}trial-${id}`);
  if (tr) tr.scrollIntoView({ block: "center" });
  const slot = S.compare && S.views[0] ? 1 : 0;
  openView(slot, "trial", id, slot ? S.k : undefined, lg);
}

async function showOverview() {
  const t0 = performance.now(), cond = $("f-condition").value, lg = S.listLog || 0;
  if (!cond) return;
  let d;
  try { d = await getJSON(api({ log: lg }, `overview/${cond}`)); } catch (e) { showError(e.message); return; }
  const t1 = performance.now();
  togglePlay(false);
  S.views = [null, null]; S.compare = false; $("compare-toggle").checked = false;
  $("columns").replaceChildren(); $("controls").hidden = true; $("empty-note").hidden = true; $("ratings-pane").hidden = true;
  $("overview-pane").hidden = false;
  const path = unpackF32(d.path), place = unpackF32(d.place), runs = rowsOf(d.runs);
  S.overview = { d, runs, path, place, log: lg };
  drawOverview();
  markSelected();
  await new Promise((r) => requestAnimationFrame(() => r()));
  document.body.dataset.overviewParts = [t1 - t0, performance.now() - t1].map((x) => x.toFixed(1)).join(",");
  document.body.dataset.overviewMs = (performance.now() - t0).toFixed(1);
  document.body.dataset.overview = `${lg}:${cond}`;
  history.replaceState(null, "", location.pathname);
}

function drawOverview() {
  const O = S.overview; if (!O) return;
  const mode = $("f-mode").value, track = document.querySelector("input[name=ov-track]:checked").value;
  const pts = track === "place" ? O.place : O.path, cv = $("overview-map"), pane = $("overview-pane");
  const [bx0, by0, bx1, by1] = S.meta.plan.bounds, aspect = (bx1 - bx0 + 0.8) / (by1 - by0 + 0.8);
  const w = Math.min(pane.clientWidth || 800, Math.max(300, (window.innerHeight - 160) * aspect));
  const tr = mapTransform(w);
  cv.style.width = Math.round(w) + "px";
  const { ctx } = sizeCanvas(cv, Math.round(tr.h));
  drawPlan(ctx, tr);
  const colour = { correct: "rgba(27,120,55,0.55)", wrong_goal: "rgba(179,88,6,0.6)", failed: "rgba(155,28,28,0.6)" };
  O.hits = [];
  let shown = 0;
  O.runs.forEach((r, i) => {
    if (mode && r.mode !== mode) return;
    shown++;
    const a = O.d.offsets[i], b = O.d.offsets[i + 1];
    const judged = r.mode === "covert" && track === "place" ? r.place_outcome : r.mode === "covert" ? r.place_outcome : r.outcome;
    ctx.strokeStyle = colour[judged] || "#888"; ctx.lineWidth = 1.2; ctx.setLineDash(r.mode === "covert" && track === "path" ? [4, 3] : []);
    ctx.beginPath(); let on = false;
    for (let k = a; k < b; k++) {
      const x = pts[2 * k], y = pts[2 * k + 1];
      if (Number.isNaN(x)) { on = false; continue; }
      const X = tr.X(x), Y = tr.Y(y);
      if (on) ctx.lineTo(X, Y); else { ctx.moveTo(X, Y); on = true; }
      if ((k - a) % 4 === 0) O.hits.push([X, Y, i]);
    }
    ctx.stroke(); ctx.setLineDash([]);
  });
  $("overview-title").textContent = `${O.d.condition}${LOGS.length > 1 ? ` (log ${O.log ? "B" : "A"})` : ""}: ` +
    `${shown} runs${mode ? " (" + mode + ")" : ", overt solid, covert dashed"}; overt judged by the true path, covert by the imagined place`;
  O.tr = tr;
}

function overviewClick(e) {
  const O = S.overview; if (!O || !O.hits) return;
  const r = $("overview-map").getBoundingClientRect(), x = e.clientX - r.left, y = e.clientY - r.top;
  let best = null, bd = 64;  // within 8 px
  for (const [X, Y, i] of O.hits) { const d = (X - x) ** 2 + (Y - y) ** 2; if (d < bd) { bd = d; best = i; } }
  if (best === null) return;
  $("overview-pane").hidden = true;
  openView(0, "trial", O.runs[best].trial_id, 0, O.log);
}

function exportPng() {
  // the view as one image: each column's title, map and time panels, side by side
  if (S.overview && !$("overview-pane").hidden) return $("overview-map").toDataURL("image/png");
  const cols = [...document.querySelectorAll("#columns .col")];
  if (!cols.length) return null;
  const dpr = window.devicePixelRatio || 1, pad = 8;
  const parts = cols.map((col) => [...col.querySelectorAll("canvas")]);
  const colW = parts.map((cs) => Math.max(...cs.map((c) => c.width)));
  const colH = parts.map((cs) => cs.reduce((a, c) => a + c.height + pad, 40 * dpr));
  const out = document.createElement("canvas");
  out.width = colW.reduce((a, b) => a + b + pad * dpr, pad * dpr); out.height = Math.max(...colH) + pad * dpr;
  const ctx = out.getContext("2d");
  ctx.fillStyle = "#fff"; ctx.fillRect(0, 0, out.width, out.height);
  let x = pad * dpr;
  cols.forEach((col, j) => {
    ctx.fillStyle = "#222"; ctx.font = `${12 * dpr}px system-ui`;
    ctx.fillText(col.querySelector("h3").textContent.slice(0, 120), x, 16 * dpr);
    ctx.fillText(col.querySelector(".step-label").textContent.slice(0, 120), x, 32 * dpr);
    let y = 40 * dpr;
    for (const c of parts[j]) { ctx.drawImage(c, x, y); y += c.height + pad; }
    x += colW[j] + pad * dpr;
  });
  return out.toDataURL("image/png");
}

function downloadPng() {
  const url = exportPng(); if (!url) return;
  const a = document.createElement("a"), v = S.views[0];
  a.href = url; a.download = S.overview ? `overview-${S.overview.d.condition}.png` : `explore-${v.kind}-${v.id}-step-${S.k}.png`;
  document.body.appendChild(a); a.click(); a.remove();
}

async function setupWorkbench() {
  $("f-id").addEventListener("keydown", searchId);
  $("overview").addEventListener("click", showOverview);
  $("overview-map").addEventListener("click", overviewClick);
  for (const r of document.querySelectorAll("input[name=ov-track]")) r.addEventListener("change", drawOverview);
  $("f-mode").addEventListener("change", () => { if (S.overview && !$("overview-pane").hidden) drawOverview(); });
  $("export-png").addEventListener("click", downloadPng);
  $("columns").addEventListener("click", async (e) => {
    const b = e.target.closest("button.copy"); if (!b) return;
    const text = $(`rerun-${b.dataset.col}`).textContent;
    try { await navigator.clipboard.writeText(text); b.textContent = "copied"; }
    catch (err) { const r = document.createRange(); r.selectNodeContents($(`rerun-${b.dataset.col}`)); getSelection().removeAllRanges(); getSelection().addRange(r); b.textContent = "selected: Ctrl-C"; }
    setTimeout(() => { b.textContent = "copy"; }, 1500);
  });
  if (LOGS.length > 1) {
    S.trialsB = rowsOf(await getJSON("/api/log/1/trials"));
    const o = document.createElement("option"); o.value = "1"; o.textContent = "the other log (same mode)"; $("compare-log").appendChild(o);
    $("compare-log").value = "1"; $("compare-log-wrap").hidden = false;
    const l = document.createElement("option"); l.value = "1"; l.textContent = `log B (${LOGS[1].learner || ""} seed ${LOGS[1].seed})`;
    $("list-log").appendChild(l); $("list-log").options[0].textContent = `log A (${LOGS[0].learner || ""} seed ${LOGS[0].seed})`;
    $("list-log").hidden = false;
    $("list-log").addEventListener("change", () => { S.listLog = +$("list-log").value; renderList(); });
    $("compare-log").addEventListener("change", async () => {
      if (!S.compare) return;
      const p = partner(S.views[0]); if (p) await openView(1, "trial", p.trial_id, S.k, p.log);
    });
  }
}

// ---------------------------------------------------------------- start
async function main() {
  try {
    const [meta, trials, demos, logs] = await Promise.all([getJSON("/api/meta"), getJSON("/api/trials"), getJSON("/api/demos"),
      getJSON("/api/logs").catch(() => [])]);
    S.meta = meta; S.trials = rowsOf(trials); S.demos = rowsOf(demos); S.trialsB = [];
    LOGS.push(...logs);
  } catch (e) { showError(`cannot load the log: ${e.message}`); return; }
  $("run-info").textContent = `${S.meta.run_id || "run"}${S.meta.profile ? ", profile " + S.meta.profile : ""}` +
    ` · ${S.trials.length} trials · ${S.demos.length} demonstrations · ${S.meta.plan.name}`;
  setupFilters(); renderList();
  $("list").addEventListener("click", (e) => {
    const tr = e.target.closest("tbody tr"); if (!tr) return;
    const slot = S.compare && S.views[0] ? 1 : 0;
    openView(slot, tr.dataset.kind, +tr.dataset.id, slot ? S.k : undefined, +(tr.dataset.log || 0));
  });
  for (const tab of ["trials", "demos", "ratings"]) $(`tab-${tab}`).addEventListener("click", () => setTab(tab));
  await setupWorkbench();
  $("slider").addEventListener("input", () => { togglePlay(false); setStep(+$("slider").value); });
  $("play").addEventListener("click", () => togglePlay());
  $("compare-toggle").addEventListener("change", async () => {
    S.compare = $("compare-toggle").checked;
    if (!S.compare) { S.views[1] = null; layout(); setStep(S.k); markSelected(); return; }
    const p = partner(S.views[0]);
    if (p) await openView(1, "trial", p.trial_id, S.k, p.log);
  });
  $("help-link").addEventListener("click", (e) => e.preventDefault());
  document.addEventListener("keydown", keys);
  document.addEventListener("click", (e) => {
    if (S.pinned && !e.target.closest("#hover-info") && !e.target.closest("canvas.panel")) { S.pinned = false; $("hover-info").style.display = "none"; }
  });
  let resizeTimer = null;
  window.addEventListener("resize", () => { clearTimeout(resizeTimer); resizeTimer = setTimeout(() => { if (S.views[0]) { drawStatic(); setStep(S.k); } }, 150); });
  window.addEventListener("hashchange", () => readHash());  // a pasted or edited URL (writeHash replaces silently)
  await readHash();
  document.body.dataset.state = "ready";
}

window.__explore = S;  // read by the browser tests and the benchmark (docs/explore.md)
S.margins = [PL, PR]; S.logs = LOGS; window.__exportPng = exportPng;
main();
