// lfhcp-data viewer: pick a sequence, scrub its 47 steps. Reads the viewer's JSON API only; no CDN.
// The scene canvas reports what it drew on data attributes (data-sequence, data-step, data-beams,
// data-beam-sum-mm), so a test can compare the drawing with /api/sequence/<id>.
"use strict";

const COLORS = { critical: "#d62728", random: "#1f77b4", beam: "rgba(44,160,44,0.35)", hit: "#2ca02c", goal: "#9467bd", path: "#555" };
const state = { info: null, seq: null, step: 0, timer: null, offset: 0, limit: 25, query: {} };
const $ = (id) => document.getElementById(id);

async function api(path) {
  const response = await fetch(path), text = await response.text();
  let body;
  try { body = JSON.parse(text); } catch { throw new Error(`${path}: ${response.status} ${response.statusText}, not JSON`); }
  if (!response.ok) throw new Error(body.error || `${path}: ${response.status} ${response.statusText}`);
  return body;
}

// Every action runs through act(): what goes wrong (the API's error message, a lost connection) is
// shown in #error until the next action, never left in the console alone.
function act(action) {
  return (...args) => {
    $("error").hidden = true;
    delete document.body.dataset.error;
    return action(...args).catch(report);
  };
}

function report(error) {
  $("error").textContent = error.message;
  $("error").hidden = false;
  document.body.dataset.error = error.message;
}

async function start() {
  state.info = await api("/api/info");
  const c = state.info.counts;
  $("dataset").textContent = `dataset ${state.info.version} · ${c.sequences.toLocaleString()} sequences · ${c.windows.toLocaleString()} windows · licence ${state.info.licence}`;
  for (const [name, values] of [["kind", state.info.kinds], ["split", state.info.splits]]) {
    const select = document.querySelector(`select[name=${name}]`);
    for (const v of values) select.add(new Option(v, v));
  }
  $("step").max = state.info.steps - 1;
  $("search").addEventListener("submit", act(async (e) => { e.preventDefault(); state.offset = 0; state.query = Object.fromEntries(new FormData(e.target)); await list(); }));
  $("prev").addEventListener("click", act(async () => { state.offset = Math.max(0, state.offset - state.limit); await list(); }));
  $("next").addEventListener("click", act(async () => { state.offset += state.limit; await list(); }));
  $("step").addEventListener("input", (e) => { stop(); show(Number(e.target.value)); });
  $("play").addEventListener("click", () => (state.timer ? stop() : play()));
  const params = new URLSearchParams(location.search);
  await list();
  const first = params.has("sequence") ? Number(params.get("sequence")) : (document.querySelector("#list tbody tr") || {}).dataset?.id;
  if (first !== undefined) await open(Number(first), Number(params.get("step") || 0));
}

async function list() {
  const q = new URLSearchParams({ ...state.query, offset: state.offset, limit: state.limit });
  for (const [k, v] of [...q.entries()]) if (v === "") q.delete(k);
  const page = await api(`/api/sequences?${q}`);
  if (page.offset >= page.total && page.total > 0) { state.offset = Math.max(0, page.total - state.limit); return list(); }
  const body = document.querySelector("#list tbody");
  body.replaceChildren(...page.rows.map((r) => {
    const tr = document.createElement("tr");
    tr.dataset.id = r.sequence_id;
    for (const v of [r.sequence_id, r.window_id, r.sample_id, r.kind, r.split, r.n_critical, r.n_random]) tr.insertCell().textContent = v;
    tr.addEventListener("click", act(() => open(r.sequence_id, 0)));
    if (state.seq && state.seq.sequence_id === r.sequence_id) tr.classList.add("selected");
    return tr;
  }));
  $("page").textContent = page.total ? `${page.offset + 1}-${page.offset + page.rows.length} of ${page.total.toLocaleString()}` : "no match";
}

async function open(id, step) {
  stop();
  for (const tr of document.querySelectorAll("#list tbody tr")) tr.classList.toggle("selected", Number(tr.dataset.id) === id);
  try {
    state.seq = await api(`/api/sequence/${id}`);
  } catch (error) {  // what is drawn is another sequence now: say so, and grey it out
    $("title").textContent = `sequence ${id} could not be read`;
    $("facts").replaceChildren();
    $("stage").classList.add("stale");
    throw error;
  }
  $("stage").classList.remove("stale");
  const s = state.seq;
  $("title").textContent = `sequence ${s.sequence_id}`;
  const facts = { window: s.window_id, sample: s.sample_id, kind: s.kind, split: s.split, "critical / random": `${s.n_critical} / ${s.n_random}`,
    recording: s.recording, "base step": s.base_step, "coverage cells": s.coverage.cells.length };
  $("facts").replaceChildren(...Object.entries(facts).flatMap(([k, v]) => { const dt = document.createElement("dt"); dt.textContent = k; const dd = document.createElement("dd"); dd.textContent = v; return [dt, dd]; }));
  state.bounds = bounds(s);
  show(Math.min(Math.max(step, 0), state.info.steps - 1));
}

function play() {
  $("play").textContent = "pause";
  state.timer = setInterval(() => show((state.step + 1) % state.info.steps), state.info.scan_dt_s * 1000);
}

function stop() {
  if (state.timer) clearInterval(state.timer);
  state.timer = null;
  $("play").textContent = "play";
}

function show(step) {
  state.step = step;
  $("step").value = step;
  const s = state.seq, [v, w] = s.cmd[step];
  $("step-label").textContent = `step ${step} · t = ${(step * state.info.scan_dt_s).toFixed(1)} s · v ${v.toFixed(2)} m/s · ω ${w.toFixed(2)} rad/s`;
  drawScene(s, step);
  drawCommands(s, step);
  drawCoverage(s, step);
}

function bounds(s) {
  const xs = s.pose.map((p) => p[0]), ys = s.pose.map((p) => p[1]), reach = state.info.max_range_mm / 1000;
  return { x0: Math.min(...xs) - reach, x1: Math.max(...xs) + reach, y0: Math.min(...ys) - reach, y1: Math.max(...ys) + reach };
}

function drawScene(s, step) {
  const canvas = $("scene"), ctx = canvas.getContext("2d"), b = state.bounds;
  const scale = Math.min(canvas.width / (b.x1 - b.x0), canvas.height / (b.y1 - b.y0));
  const ox = (canvas.width - scale * (b.x1 - b.x0)) / 2, oy = (canvas.height - scale * (b.y1 - b.y0)) / 2;
  const px = (x) => ox + (x - b.x0) * scale, py = (y) => canvas.height - oy - (y - b.y0) * scale;  // window frame: x right, y up
  ctx.clearRect(0, 0, canvas.width, canvas.height);
  ctx.fillStyle = "#fbfbfb"; ctx.fillRect(0, 0, canvas.width, canvas.height);
  ctx.strokeStyle = "#eee"; ctx.lineWidth = 1;
  for (let x = Math.ceil(b.x0); x <= b.x1; x++) line(ctx, [[px(x), py(b.y0)], [px(x), py(b.y1)]]);
  for (let y = Math.ceil(b.y0); y <= b.y1; y++) line(ctx, [[px(b.x0), py(y)], [px(b.x1), py(y)]]);

  for (const o of s.obstacles) {  // tracks, then the obstacle now
    ctx.strokeStyle = COLORS[o.kind]; ctx.globalAlpha = 0.45; ctx.lineWidth = 1.5;
    line(ctx, o.track.map(([x, y]) => [px(x), py(y)]));
    ctx.globalAlpha = 0.3; ctx.fillStyle = COLORS[o.kind];
    const [x, y] = o.track[step];
    ctx.beginPath(); ctx.arc(px(x), py(y), o.radius * scale, 0, 2 * Math.PI); ctx.fill();
    ctx.globalAlpha = 1; ctx.lineWidth = 1.5; ctx.stroke();
  }
  ctx.strokeStyle = COLORS.critical; ctx.lineWidth = 2.5;
  for (const c of s.critical_points) {
    const x = px(c.x), y = py(c.y), d = 6;
    line(ctx, [[x - d, y - d], [x + d, y + d]]); line(ctx, [[x - d, y + d], [x + d, y - d]]);
    ctx.fillStyle = COLORS.critical; ctx.font = "11px system-ui"; ctx.fillText(`t=${(c.step * state.info.scan_dt_s).toFixed(1)}s`, x + 7, y - 7);
  }

  ctx.strokeStyle = COLORS.path; ctx.lineWidth = 2; ctx.setLineDash([5, 4]);
  line(ctx, s.pose.map(([x, y]) => [px(x), py(y)]));
  ctx.setLineDash([]);

  const [rx, ry, yaw] = s.pose[step], scan = s.scans_mm[step], fov = state.info.field_of_view_deg, n = state.info.beams;
  let beams = 0, sum = 0;
  ctx.lineWidth = 1;
  for (let i = 0; i < n; i++) {
    const mm = scan[i];
    if (mm >= state.info.max_range_mm) continue;
    const a = yaw + (fov[0] + (i * (fov[1] - fov[0])) / (n - 1)) * Math.PI / 180, r = mm / 1000;
    const ex = px(rx + r * Math.cos(a)), ey = py(ry + r * Math.sin(a));
    ctx.strokeStyle = COLORS.beam; line(ctx, [[px(rx), py(ry)], [ex, ey]]);
    ctx.fillStyle = COLORS.hit; ctx.fillRect(ex - 1.5, ey - 1.5, 3, 3);
    beams += 1; sum += mm;
  }

  const { length, width } = state.info.footprint_m, cy = Math.cos(yaw), sy = Math.sin(yaw);
  const corners = [[length / 2, width / 2], [-length / 2, width / 2], [-length / 2, -width / 2], [length / 2, -width / 2], [length / 2, width / 2]];
  ctx.fillStyle = "rgba(255,221,0,0.8)"; ctx.strokeStyle = "#333"; ctx.lineWidth = 1.5;
  ctx.beginPath();
  corners.forEach(([a, c], k) => { const x = px(rx + a * cy - c * sy), y = py(ry + a * sy + c * cy); k ? ctx.lineTo(x, y) : ctx.moveTo(x, y); });
  ctx.fill(); ctx.stroke();
  const [gx, gy] = s.goal[step];  // robot frame -> window frame
  ctx.strokeStyle = COLORS.goal; ctx.lineWidth = 3;
  arrow(ctx, px(rx), py(ry), px(rx + gx * cy - gy * sy), py(ry + gx * sy + gy * cy));

  Object.assign(canvas.dataset, { sequence: s.sequence_id, step, beams, beamSumMm: sum, ready: "true" });
}

function drawCommands(s, step) {
  const canvas = $("commands"), ctx = canvas.getContext("2d"), n = s.cmd.length, pad = 30;
  ctx.clearRect(0, 0, canvas.width, canvas.height);
  const values = s.cmd.flat(), lo = Math.min(0, ...values), hi = Math.max(0.1, ...values);
  const x = (t) => pad + (t * (canvas.width - 2 * pad)) / (n - 1), y = (v) => canvas.height - 15 - ((v - lo) * (canvas.height - 30)) / (hi - lo);
  ctx.strokeStyle = "#ccc"; line(ctx, [[pad, y(0)], [canvas.width - pad, y(0)]]);
  for (const [k, color, label] of [[0, "#1f77b4", "v (m/s)"], [1, "#ff7f0e", "ω (rad/s)"]]) {
    ctx.strokeStyle = color; ctx.lineWidth = 2;
    line(ctx, s.cmd.map((c, t) => [x(t), y(c[k])]));
    ctx.fillStyle = color; ctx.font = "11px system-ui"; ctx.fillText(label, pad + 4 + k * 70, 12);
  }
  ctx.strokeStyle = "#333"; ctx.lineWidth = 1; line(ctx, [[x(step), 14], [x(step), canvas.height - 10]]);
}

function drawCoverage(s, step) {
  const canvas = $("coverage"), ctx = canvas.getContext("2d"), cov = s.coverage, cx = canvas.width / 2, cy = canvas.height / 2;
  const r0 = cov.r_edges[0], r1 = cov.r_edges[cov.r_edges.length - 1], inner = 18, outer = cx - 10;
  const radius = (r) => inner + ((r - r0) * (outer - inner)) / (r1 - r0);
  const point = (r, th) => [cx - radius(r) * Math.sin(th * Math.PI / 180), cy - radius(r) * Math.cos(th * Math.PI / 180)];  // ahead up, left left
  ctx.clearRect(0, 0, canvas.width, canvas.height);
  ctx.strokeStyle = "#e4e4e4"; ctx.lineWidth = 1;
  for (const r of cov.r_edges) { ctx.beginPath(); ctx.arc(cx, cy, radius(r), 0, 2 * Math.PI); ctx.stroke(); }
  for (let k = 0; k < cov.theta_edges.length; k += 6) line(ctx, [point(r0, cov.theta_edges[k]), point(r1, cov.theta_edges[k])]);
  const cell = (ri, ti, color) => {
    const [a, b] = [cov.theta_edges[ti], cov.theta_edges[ti + 1]], pts = [];
    for (let j = 0; j <= 4; j++) pts.push(point(cov.r_edges[ri + 1], a + ((b - a) * j) / 4));
    for (let j = 4; j >= 0; j--) pts.push(point(cov.r_edges[ri], a + ((b - a) * j) / 4));
    ctx.fillStyle = color; ctx.beginPath(); pts.forEach(([x, y], k) => (k ? ctx.lineTo(x, y) : ctx.moveTo(x, y))); ctx.closePath(); ctx.fill();
  };
  for (const [ri, ti] of cov.cells) cell(ri, ti, "rgba(214,39,40,0.25)");
  for (const [ri, ti] of cov.steps[step]) cell(ri, ti, "rgba(214,39,40,0.9)");
  ctx.fillStyle = "#333"; ctx.fillRect(cx - 3, cy - 5, 6, 10);
  ctx.font = "10px system-ui"; ctx.fillText("ahead", cx - 14, 10);
  $("coverage-note").textContent = `${cov.cells.length} of ${(cov.r_edges.length - 1) * (cov.theta_edges.length - 1)} Table I bins filled; ${cov.steps[step].length} at this step (dark).`;
  canvas.dataset.cells = cov.cells.length;
}

function line(ctx, points) {
  ctx.beginPath();
  points.forEach(([x, y], k) => (k ? ctx.lineTo(x, y) : ctx.moveTo(x, y)));
  ctx.stroke();
}

function arrow(ctx, x0, y0, x1, y1) {
  const a = Math.atan2(y1 - y0, x1 - x0), h = 8;
  line(ctx, [[x0, y0], [x1, y1]]);
  line(ctx, [[x1 - h * Math.cos(a - 0.5), y1 - h * Math.sin(a - 0.5)], [x1, y1], [x1 - h * Math.cos(a + 0.5), y1 - h * Math.sin(a + 0.5)]]);
}

act(start)();
