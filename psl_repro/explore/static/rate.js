// psl_repro rating page: the covert runs of a log one at a time, blinded, as the paper judged them
// (Section 7, Figure 5B). It knows runs only by their position k in this rater's order
// (explore/rating.py); nothing it receives names the condition, goal, judgement or trial id.
"use strict";

const R = { meta: null, round: "path", state: null, k: 0, item: null, busy: false };
const $ = (id) => document.getElementById(id);

async function api(url, body) {
  const opts = body === undefined ? {} : { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) };
  const r = await fetch(url, opts);
  const d = await r.json();
  if (!r.ok) throw new Error(d.error || `${url}: HTTP ${r.status}`);
  return d;
}

function showProgress() {
  const s = R.state;
  $("rater").textContent = `rater ${s.rater}`;
  $("progress").textContent = `run ${R.k + 1} of ${s.n} · ${s.answered} of ${s.n} rated in this round`;
  $("progress-fill").style.width = `${(100 * s.answered) / Math.max(1, s.n)}%`;
  $("round-label").textContent = s.round_label;
  const a = s.answers[R.k];
  for (const b of document.querySelectorAll("#choices button")) b.classList.toggle("chosen", b.dataset.value === a);
  $("prev").disabled = R.k <= 0; $("next").disabled = R.k >= s.n - 1;
  const done = s.answered === s.n;
  $("done").hidden = !done;
  $("done").textContent = done ? `All ${s.n} runs of this round are rated. You may still go back and change an answer.` : "";
  document.body.dataset.answered = s.answered;
}

function writeHash() {
  const h = `#round=${R.round}&k=${R.k}`;
  if (location.hash !== h) history.replaceState(null, "", h);
}

async function show(k) {
  const t0 = performance.now();
  R.k = Math.max(0, Math.min(R.state.n - 1, k));
  const it = await api(`/api/rate/${R.round}/${R.k}`);
  const t1 = performance.now();
  R.item = it;
  draw(it);
  showProgress(); writeHash();
  await new Promise((r) => requestAnimationFrame(() => r()));
  document.body.dataset.loadParts = [t1 - t0, performance.now() - t1].map((x) => x.toFixed(1)).join(",");
  document.body.dataset.loadMs = (performance.now() - t0).toFixed(1);
  document.body.dataset.shown = `${R.round}:${R.k}`;
}

function draw(it) {
  const cv = $("rate-map"), P = R.meta.plan, dpr = window.devicePixelRatio || 1;
  const pose = unpackF32(it.pose), imag = unpackF32(it.imagined), laser = unpackF32(it.laser);
  const n = it.steps, place = it.round === "place", src = place ? imag : pose;
  // the floor plan, widened to wherever the drawn track goes (a dead-reckoned path may leave the flat)
  let [bx0, by0, bx1, by1] = P.bounds;
  for (let k = 0; k < n; k++) {
    const x = src[3 * k], y = src[3 * k + 1];
    if (Number.isNaN(x)) continue;
    bx0 = Math.min(bx0, x); bx1 = Math.max(bx1, x); by0 = Math.min(by0, y); by1 = Math.max(by1, y);
  }
  const aspect = (bx1 - bx0 + 0.8) / (by1 - by0 + 0.8);
  const w = Math.min(cv.parentNode.clientWidth || 800, Math.max(320, (window.innerHeight - 90) * aspect));
  const tr = planTransform(P, w, [bx0, by0, bx1, by1]);
  cv.style.width = Math.round(w) + "px"; cv.style.height = Math.round(tr.h) + "px";
  cv.width = Math.round(w * dpr); cv.height = Math.round(tr.h * dpr);
  const ctx = cv.getContext("2d"); ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  drawPlanOn(ctx, tr, P);
  const C = R.meta.sector_centres, ns = C.length;
  // the percepts the model generated, one scan a second, drawn from the pose they belong to
  ctx.strokeStyle = "rgba(214,39,40,0.45)"; ctx.lineWidth = 0.8; ctx.beginPath();
  for (let j = 0, k = 0; k < n; j++, k += it.every) {
    const x = src[3 * k], y = src[3 * k + 1], th = src[3 * k + 2];
    if (Number.isNaN(x)) continue;
    for (let i = 0; i < ns; i++) {
      const r = Math.min(laser[j * ns + i], R.meta.laser_range), a = th + C[i];
      ctx.moveTo(tr.X(x), tr.Y(y)); ctx.lineTo(tr.X(x + r * Math.cos(a)), tr.Y(y + r * Math.sin(a)));
    }
  }
  ctx.stroke();
  if (!place) {  // the path reconstructed from the covert actions (the black line of Figure 5B)
    ctx.strokeStyle = "#000"; ctx.lineWidth = 1.8; ctx.beginPath();
    for (let k = 0; k < n; k++) { const X = tr.X(pose[3 * k]), Y = tr.Y(pose[3 * k + 1]); k ? ctx.lineTo(X, Y) : ctx.moveTo(X, Y); }
    ctx.stroke();
    ctx.fillStyle = "#000";
    for (let k = 0; k < n; k += it.every) { ctx.beginPath(); ctx.arc(tr.X(pose[3 * k]), tr.Y(pose[3 * k + 1]), 2, 0, 2 * Math.PI); ctx.fill(); }
  } else {  // where the demonstrations recorded each predicted percept, coloured by time
    for (let k = 0; k < n; k++) {
      const x = imag[3 * k]; if (Number.isNaN(x)) continue;
      ctx.fillStyle = ramp(k / Math.max(1, n - 1)); ctx.fillRect(tr.X(x) - 1.5, tr.Y(imag[3 * k + 1]) - 1.5, 3, 3);
    }
  }
  ctx.beginPath(); ctx.arc(tr.X(pose[0]), tr.Y(pose[1]), 5, 0, 2 * Math.PI); ctx.strokeStyle = "#0072B2"; ctx.lineWidth = 2; ctx.stroke();
  $("rate-legend").innerHTML = (place
    ? "coloured dots: the imagined place of each step, dark violet (start) → yellow (end)"
    : "black: the path reconstructed from the simulated actions, a dot a second") +
    " · red rays: the simulated laser percepts, one scan a second · blue ring: the start · " +
    `${(n * R.meta.dt).toFixed(1)} s simulated`;
}

async function answer(value) {
  if (R.busy) return;
  R.busy = true;
  try {
    R.state = await api(`/api/rate/${R.round}/${R.k}`, { answer: value });
    showProgress();
    const nxt = R.state.answers.findIndex((a, i) => i > R.k && a === null);
    const go = nxt >= 0 ? nxt : (R.state.next ?? R.k);
    if (go !== R.k) await show(go);
  } catch (e) { $("done").hidden = false; $("done").textContent = e.message; }
  finally { R.busy = false; }
}

async function setRound(rnd, k) {
  R.round = rnd;
  $(rnd === "path" ? "round-path" : "round-place").checked = true;
  R.state = await api(`/api/rate/${rnd}/state`);
  await show(k ?? R.state.next ?? 0);
}

async function main() {
  try {
    R.meta = await api("/api/meta");
    const p = new URLSearchParams(location.hash.slice(1));
    const rnd = p.get("round") === "place" ? "place" : "path";
    R.state = await api(`/api/rate/${rnd}/state`);
    const box = $("choices");
    R.state.choices.forEach((c, i) => {
      const b = document.createElement("button"); b.dataset.value = c.value; b.id = `choice-${c.value}`;
      b.textContent = `[${i + 1}]  ${c.label}`; b.addEventListener("click", () => answer(c.value)); box.appendChild(b);
    });
    $("nkeys").textContent = R.state.choices.length;
    const k = p.has("k") ? +p.get("k") : undefined;
    await setRound(rnd, Number.isFinite(k) ? k : undefined);
  } catch (e) {
    $("rate-plot").textContent = `cannot rate: ${e.message}`; return;
  }
  $("prev").addEventListener("click", () => show(R.k - 1));
  $("next").addEventListener("click", () => show(R.k + 1));
  $("next-open").addEventListener("click", () => show(R.state.next ?? R.k));
  for (const r of document.querySelectorAll("input[name=round]")) r.addEventListener("change", () => setRound(r.value));
  document.addEventListener("keydown", (e) => {
    if (e.key === "ArrowRight") show(R.k + 1);
    else if (e.key === "ArrowLeft") show(R.k - 1);
    else if (/^[1-9]$/.test(e.key) && +e.key <= R.state.choices.length) answer(R.state.choices[+e.key - 1].value);
    else return;
    e.preventDefault();
  });
  let timer = null;
  window.addEventListener("resize", () => { clearTimeout(timer); timer = setTimeout(() => R.item && draw(R.item), 150); });
  document.body.dataset.state = "ready";
}

window.__rate = R;  // read by the browser tests and the benchmark
main();
