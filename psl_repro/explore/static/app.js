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
const OUTCOME_SHORT = { correct: "correct", wrong_goal: "other", failed: "failed" };
const PANELS = [
  { key: "lam", label: "λ responsibility", signal: true },
  { key: "delta", label: "δ prediction error", signal: true },
  { key: "gamma", label: "γ confidence", signal: true },
  { key: "matching", label: "matching hypotheses (grey: fallback)" },
  { key: "commands", label: "commands: u_lin m/s (black), u_ang rad/s (red)" },
];

function ctxColor(c) { const i = S.meta.contexts.indexOf(c); return CONTEXT_COLORS[(i < 0 ? 0 : i) % CONTEXT_COLORS.length]; }
function fmt(v, d = 2) { return v === null || v === undefined ? "–" : Number(v).toFixed(d); }

// viridis-like ramp for time along the imagined-place track
const RAMP = [[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]];
function ramp(f) {
  f = Math.min(1, Math.max(0, f)) * (RAMP.length - 1);
  const i = Math.min(RAMP.length - 2, Math.floor(f)), u = f - i, a = RAMP[i], b = RAMP[i + 1];
  return `rgb(${a.map((v, j) => Math.round(v + (b[j] - v) * u)).join(",")})`;
}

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
  const trials = S.tab === "trials";
  for (const el of document.querySelectorAll("#filters select")) el.disabled = !trials;
  let rows, cols;
  if (trials) {
    const f = { condition: $("f-condition").value, mode: $("f-mode").value, outcome: $("f-outcome").value,
      place_outcome: $("f-place").value, sensory_outcome: $("f-sensory").value, end_reason: $("f-end").value,
      lambda_mode: $("f-lambda").value };
    rows = S.trials.filter((r) => Object.entries(f).every(([k, v]) => !v || String(r[k]) === v));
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
    tr.dataset.kind = trials ? "trial" : "demo"; tr.dataset.id = id;
    tr.id = `row-${tr.dataset.kind}-${id}`;
    for (const [k] of cols) {
      const td = document.createElement("td"); let v = r[k];
      if (k.endsWith("outcome") && v) { td.className = "o-" + v; v = OUTCOME_SHORT[v] || v; }
      if (k === "duration_s") v = fmt(v, 1);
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
  S.views.forEach((v, i) => { if (v) { const tr = $(`row-${v.kind}-${v.id}`); if (tr) tr.classList.add(i ? "selected2" : "selected"); } });
}

// ---------------------------------------------------------------- opening a trial
async function openView(slot, kind, id, step) {
  const t0 = performance.now();
  let d;
  try { d = await getJSON(`/api/${kind}/${id}`); }
  catch (e) { showError(e.message); return; }
  const t1 = performance.now();
  const v = { kind, id, d, n: d.n, slot };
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
  S.views.forEach((v, i) => {
    if (!v) return;
    const col = document.createElement("div"); col.className = "col"; col.id = `col-${i}`;
    const r = v.d.row;
    const title = v.kind === "trial"
      ? `trial ${v.id}: ${r.condition}, ${r.mode}, repetition ${r.repetition} — path ${r.outcome}` +
        `${r.goal_time_s !== null ? " (" + fmt(r.goal_time_s) + " s)" : ""}, place ${r.place_outcome ?? "–"}` +
        `, sensory ${r.sensory_outcome ?? "–"}; ended by ${r.end_reason}`
      : `demonstration ${v.id}: ${r.behavior} (context ${r.context}), ${fmt(r.duration_s, 1)} s`;
    col.innerHTML = `<h3>${title}</h3><div class="step-label" id="step-label-${i}"></div>` +
      `<canvas class="map" id="map-${i}"></canvas><div class="legend" id="legend-${i}"></div>`;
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
    legend(v, i);
  });
  const n = maxSteps();
  $("slider").max = Math.max(0, n - 1);
  drawStatic();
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

function mapTransform(w) {
  const [x0, y0, x1, y1] = S.meta.plan.bounds, pad = 0.4;
  const s = w / (x1 - x0 + 2 * pad), h = (y1 - y0 + 2 * pad) * s;
  return { s, h, X: (x) => (x - x0 + pad) * s, Y: (y) => (y1 + pad - y) * s };
}

function offscreen(cv) {
  const o = document.createElement("canvas"); o.width = cv.width; o.height = cv.height; return o;
}

function drawStatic() {
  const T = maxSteps();
  for (const v of S.views) {
    if (!v) continue;
    // map background: rooms, furniture, walls, goal circles, the path and the imagined-place track
    // as wide as the column, but no taller than about half the window, so the time panels stay in view
    const [bx0, by0, bx1, by1] = S.meta.plan.bounds, aspect = (bx1 - bx0 + 0.8) / (by1 - by0 + 0.8);
    const w = Math.min(v.mapCanvas.parentNode.clientWidth || 500, Math.max(260, window.innerHeight * 0.5) * aspect);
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
      const { ctx: c, w: pw, h } = sizeCanvas(pn.cv, pn.p.key === "matching" ? 60 : 54);
      pn.w = pw; pn.h = h; pn.T = T;
      drawPanel(c, v, pn.p.key, pw, h, T);
      pn.bg = offscreen(pn.cv); pn.bg.getContext("2d").drawImage(pn.cv, 0, 0);
    }
  }
}

function drawPlan(ctx, tr) {
  const P = S.meta.plan;
  ctx.fillStyle = "#fff"; ctx.fillRect(0, 0, 1e4, 1e4);
  const poly = (pts) => { ctx.beginPath(); pts.forEach(([x, y], i) => (i ? ctx.lineTo(tr.X(x), tr.Y(y)) : ctx.moveTo(tr.X(x), tr.Y(y)))); ctx.closePath(); };
  ctx.font = "11px system-ui"; ctx.textAlign = "center";
  for (const r of P.rooms) {
    poly(r.polygon); ctx.fillStyle = "#f3f6f9"; ctx.fill(); ctx.strokeStyle = "#dfe6ec"; ctx.lineWidth = 1; ctx.stroke();
    const xs = r.polygon.map((p) => p[0]), ys = r.polygon.map((p) => p[1]);
    ctx.fillStyle = "#9aa7b1"; ctx.textAlign = "left"; ctx.fillText(r.name.replace("_", " "), tr.X(Math.min(...xs)) + 3, tr.Y(Math.max(...ys)) + 11);
    ctx.textAlign = "center";
  }
  for (const f of P.furniture) { poly(f.polygon); ctx.fillStyle = "#d9d9d9"; ctx.fill(); }
  ctx.strokeStyle = "#111"; ctx.lineWidth = 2.2;
  for (const wl of P.walls) { ctx.beginPath(); wl.forEach(([x, y], i) => (i ? ctx.lineTo(tr.X(x), tr.Y(y)) : ctx.moveTo(tr.X(x), tr.Y(y)))); ctx.stroke(); }
  for (const a of P.areas) {
    ctx.beginPath(); ctx.arc(tr.X(a.x), tr.Y(a.y), (a.goal ? P.goal_radius : a.radius) * tr.s, 0, 2 * Math.PI);
    ctx.strokeStyle = a.goal ? "#1b7837" : "#888"; ctx.setLineDash(a.goal ? [] : [3, 3]); ctx.lineWidth = 1.2; ctx.stroke(); ctx.setLineDash([]);
    ctx.fillStyle = "#444"; ctx.fillText(`${a.label} ${a.name}`, tr.X(a.x), tr.Y(a.y) - (P.goal_radius * tr.s) - 3);
  }
}

function series(v, key) {
  // [[values, colour], ...] of a panel
  const st = v.d.steps;
  if (key === "matching") return [[st.n_matching, "#333"]];
  if (key === "commands") return [[st.u_lin, "#111"], [st.u_ang, "#d62728"]];
  return Object.keys(v.sig).map((c) => [v.sig[c][key], ctxColor(c)]);
}

function drawPanel(ctx, v, key, w, h, T) {
  const dt = S.meta.dt, L = 4, R = 4, top = 3, bot = 3;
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
  ctx.fillStyle = "#777"; ctx.font = "10px system-ui"; ctx.textAlign = "right";
  ctx.fillText(fmt(hi, key === "matching" ? 0 : 2), w - R - 2, top + 9); ctx.fillText(fmt(lo, key === "matching" ? 0 : 2), w - R - 2, h - bot - 1);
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
  let extra = "";
  if (v.kind === "trial") {
    const src = st.source_demo_id[k];
    extra = ` · matching ${st.n_matching[k]}${st.fallback[k] ? " · fallback" : ""}` +
      (src !== null ? ` · drawn hypothesis ${st.hypothesis_id[k]} (length ${st.hypothesis_length[k]}) from demo ${src} step ${st.source_step[k]}` : "");
  }
  $(`step-label-${i}`).textContent = `step ${k} / ${v.n - 1} · t = ${fmt(st.t[k])} s · u_lin ${fmt(st.u_lin[k])} · u_ang ${fmt(st.u_ang[k])}${extra}`;
  for (const pn of v.panels) {
    const c = pn.cv.getContext("2d");
    c.save(); c.setTransform(1, 0, 0, 1, 0, 0); c.drawImage(pn.bg, 0, 0); c.restore();
    const x = 4 + (S.k / Math.max(1, pn.T - 1)) * (pn.w - 8);
    c.strokeStyle = "#0072B2"; c.lineWidth = 1; c.beginPath(); c.moveTo(x, 0); c.lineTo(x, pn.h); c.stroke();
  }
}

// ---------------------------------------------------------------- provenance on hover
function hover(v, cv, e, click) {
  const r = cv.getBoundingClientRect(), pn = v.panels.find((p) => p.cv === cv);
  const k = Math.round(((e.clientX - r.left - 4) / Math.max(1, r.width - 8)) * (pn.T - 1));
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
  if (b) h += `&b=${b.kind}:${b.id}`;
  if (location.hash !== h) history.replaceState(null, "", h);
}

async function readHash() {
  const p = new URLSearchParams(location.hash.slice(1));
  const parse = (s) => { const m = /^(trial|demo):(-?\d+)$/.exec(s || ""); return m ? [m[1], +m[2]] : null; };
  const a = parse(p.get("a")), b = parse(p.get("b")), step = +(p.get("step") || 0);
  if (!a) return;
  S.compare = !!b; $("compare-toggle").checked = S.compare;
  await openView(0, a[0], a[1], step);
  if (b) await openView(1, b[0], b[1], step);
}

function partner(v) {
  // compare: the same condition and repetition in the other mode (Figures 10 and 11)
  if (!v || v.kind !== "trial") return null;
  const r = v.d.row;
  return S.trials.find((t) => t.condition === r.condition && t.repetition === r.repetition && t.mode !== r.mode) || null;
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

// ---------------------------------------------------------------- start
async function main() {
  try {
    const [meta, trials, demos] = await Promise.all([getJSON("/api/meta"), getJSON("/api/trials"), getJSON("/api/demos")]);
    S.meta = meta; S.trials = rowsOf(trials); S.demos = rowsOf(demos);
  } catch (e) { showError(`cannot load the log: ${e.message}`); return; }
  $("run-info").textContent = `${S.meta.run_id || "run"}${S.meta.profile ? ", profile " + S.meta.profile : ""}` +
    ` · ${S.trials.length} trials · ${S.demos.length} demonstrations · ${S.meta.plan.name}`;
  setupFilters(); renderList();
  $("list").addEventListener("click", (e) => {
    const tr = e.target.closest("tbody tr"); if (!tr) return;
    const slot = S.compare && S.views[0] ? 1 : 0;
    openView(slot, tr.dataset.kind, +tr.dataset.id, slot ? S.k : undefined);
  });
  $("tab-trials").addEventListener("click", () => { S.tab = "trials"; $("tab-trials").classList.add("active"); $("tab-demos").classList.remove("active"); renderList(); });
  $("tab-demos").addEventListener("click", () => { S.tab = "demos"; $("tab-demos").classList.add("active"); $("tab-trials").classList.remove("active"); renderList(); });
  $("slider").addEventListener("input", () => { togglePlay(false); setStep(+$("slider").value); });
  $("play").addEventListener("click", () => togglePlay());
  $("compare-toggle").addEventListener("change", async () => {
    S.compare = $("compare-toggle").checked;
    if (!S.compare) { S.views[1] = null; layout(); setStep(S.k); markSelected(); return; }
    const p = partner(S.views[0]);
    if (p) await openView(1, "trial", p.trial_id, S.k);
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
main();
