// The floor plan drawn on a canvas, shared by the explorer (app.js) and the rating page (rate.js):
// rooms, furniture, walls and the areas, every goal circle alike (docs/explore.md).
"use strict";

function planTransform(plan, w, bounds) {
  const [x0, y0, x1, y1] = bounds || plan.bounds, pad = 0.4;
  const s = w / (x1 - x0 + 2 * pad), h = (y1 - y0 + 2 * pad) * s;
  return { s, h, X: (x) => (x - x0 + pad) * s, Y: (y) => (y1 + pad - y) * s };
}

function drawPlanOn(ctx, tr, P) {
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

function unpackF32(b64) {
  // base64 little-endian float32 (explore/data.py packed); NaN stands for NULL
  const bin = atob(b64), u8 = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) u8[i] = bin.charCodeAt(i);
  return new Float32Array(u8.buffer);
}

// viridis-like ramp for time along the imagined-place track
const RAMP = [[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]];
function ramp(f) {
  f = Math.min(1, Math.max(0, f)) * (RAMP.length - 1);
  const i = Math.min(RAMP.length - 2, Math.floor(f)), u = f - i, a = RAMP[i], b = RAMP[i + 1];
  return `rgb(${a.map((v, j) => Math.round(v + (b[j] - v) * u)).join(",")})`;
}
