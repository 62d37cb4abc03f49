// ssti-plan web map: plain JS + SVG, no external resources. Talks to the service's JSON API.
"use strict";
const $ = (id) => document.getElementById(id);
const SVG = "http://www.w3.org/2000/svg";
const state = { mapId: null, geom: null, start: null, goal: null, scale: 1 };

function status(msg) { $("status").textContent = msg; }

async function api(method, path, body) {
  const opt = { method, headers: {} };
  if (body !== undefined) {
    opt.headers["content-type"] = "application/json";
    opt.body = JSON.stringify(body);
  }
  const r = await fetch(path, opt);
  const doc = await r.json().catch(() => ({}));
  if (!r.ok) {
    const d = doc.detail;
    const msg = Array.isArray(d) ? d.map((e) => `${e.loc.join(".")}: ${e.msg}` +
      (e.line ? ` (line ${e.line})` : "")).join("; ") : String(d || r.statusText);
    throw new Error(`${r.status}: ${msg}`);
  }
  return doc;
}

function el(tag, attrs, parent) {
  const e = document.createElementNS(SVG, tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (parent) parent.appendChild(e);
  return e;
}

const pts = (xy) => xy.map(([x, y]) => `${x},${-y}`).join(" ");  // y north -> SVG down

function clear(id) { const g = $(id); while (g.firstChild) g.removeChild(g.firstChild); }

function draw(geom) {
  for (const id of ["zones", "lanes", "mlr", "route", "driven", "marks", "picks"]) clear(id);
  const [x0, y0, x1, y1] = geom.bounds_m;
  const pad = 20 + 0.03 * Math.max(x1 - x0, y1 - y0);
  $("map").setAttribute("viewBox", `${x0 - pad} ${-y1 - pad} ${x1 - x0 + 2 * pad} ${y1 - y0 + 2 * pad}`);
  const s = Math.max(x1 - x0, y1 - y0, 50) / 800;  // metres per screen pixel, roughly
  state.scale = s;
  for (const z of geom.zones) {
    el("polygon", { class: "zone", points: pts(z.perimeter), "stroke-width": s }, $("zones"));
    for (const sp of z.spots) el("polyline", { class: "spot", points: pts(sp), "stroke-width": s }, $("zones"));
  }
  for (const l of geom.lanes) {
    el("polyline", { class: "lane", points: pts(l.xy), "stroke-width": Math.max(l.width_m * 0.25, s),
                     "data-lane": l.id }, $("lanes"));
  }
  for (const p of geom.stops) el("circle", { class: "stop", cx: p.x_m, cy: -p.y_m, r: 3 * s }, $("marks"));
  for (const p of geom.checkpoints) {
    const c = el("circle", { class: "checkpoint", cx: p.x_m, cy: -p.y_m, r: 3 * s }, $("marks"));
    el("title", {}, c).textContent = `checkpoint ${p.checkpoint} (${p.id})`;
  }
}

function nearest(x, y) {
  let best = null, bd = Infinity;
  for (const n of state.geom.nodes) {
    const d = (n.x_m - x) ** 2 + (n.y_m - y) ** 2;
    if (d < bd) { bd = d; best = n; }
  }
  return best;
}

function drawPicks() {
  clear("picks");
  const s = state.scale;
  if (state.start) el("circle", { class: "pick-start", id: "pick-start", cx: state.start.x_m, cy: -state.start.y_m, r: 5 * s }, $("picks"));
  if (state.goal) el("circle", { class: "pick-goal", id: "pick-goal", cx: state.goal.x_m, cy: -state.goal.y_m, r: 5 * s }, $("picks"));
  $("start").textContent = state.start ? state.start.id : "-";
  $("goal").textContent = state.goal ? state.goal.id : "-";
}

async function planRoute() {
  if (!state.start || !state.goal) return;
  status("routing…");
  const doc = await api("POST", `/api/maps/${state.mapId}/mlr`, { start: state.start.id, goal: state.goal.id });
  clear("route"); clear("mlr");
  const s = state.scale;
  if (!doc.route.ok) {
    $("route-info").textContent = `no route: ${doc.route.reason}`;
    status("no route");
    return;
  }
  for (const l of doc.lanes) {
    el("polyline", { class: `mlr-${l.role}`, points: pts(l.xy), "stroke-width": 2.5 * s,
                     "data-role": l.role }, $("mlr"));
  }
  el("polyline", { class: "route", id: "route-line", points: pts(doc.route.xy), "stroke-width": 1.5 * s,
                   "data-nodes": doc.route.nodes.length }, $("route"));
  $("route-info").textContent = `route ${doc.route.length_m.toFixed(1)} m, ` +
    `${doc.route.nodes.length} nodes, ${doc.lanes.length} MLR lanes`;
  status("route drawn");
}

function svgPoint(evt) {
  const svg = $("map");
  const p = svg.createSVGPoint();
  p.x = evt.clientX; p.y = evt.clientY;
  const q = p.matrixTransform(svg.getScreenCTM().inverse());
  return [q.x, -q.y];
}

async function onClick(evt) {
  if (!state.geom) return;
  const [x, y] = svgPoint(evt);
  const n = nearest(x, y);
  if (!n) return;
  if (!state.start || evt.shiftKey) state.start = n; else state.goal = n;
  drawPicks();
  try { await planRoute(); } catch (e) { status(String(e.message)); }
}

async function loadMap(body) {
  status("loading map…");
  const m = await api("POST", "/api/maps", body);
  state.mapId = m.id; state.start = null; state.goal = null;
  state.geom = await api("GET", `/api/maps/${m.id}/geometry`);
  draw(state.geom); drawPicks();
  $("route-info").textContent = "";
  $("map").dataset.mapId = m.id;
  status(`map ${m.name}: ${m.lanes} lanes, ${m.checkpoints} checkpoints`);
  if (!$("scenario").value || $("scenario").dataset.auto === "1") {
    const cp = state.geom.checkpoints.length ? state.geom.checkpoints[0].checkpoint : 1;
    $("scenario").value = `name: web\nmap: ${m.id}\nmission: [${cp}, ${cp === 1 ? 2 : 1}]\n` +
      "end: {time_limit_s: 300}\n";
    $("scenario").dataset.auto = "1";
  }
}

async function simulate() {
  try {
    status("simulation queued…");
    const sim = await api("POST", "/api/simulations", { scenario: $("scenario").value, images: false });
    let st = sim;
    while (st.status === "queued" || st.status === "running") {
      await new Promise((r) => setTimeout(r, 500));
      st = await api("GET", `/api/simulations/${sim.id}`);
      status(`simulation ${st.status}…`);
    }
    if (st.status !== "done") { status(`simulation failed: ${st.error}`); return; }
    const path = await api("GET", `/api/simulations/${sim.id}/path`);
    clear("driven");
    el("polyline", { class: "driven", id: "driven-line", points: pts(path.xy), "stroke-width": 1.2 * state.scale }, $("driven"));
    const r = st.result;
    $("sim-info").textContent = `completed ${r.completed}, ${r.checkpoints_reached.length} checkpoints, ` +
      `${r.sim_time_s} s simulated, ${r.collisions} collisions`;
    status("simulation done");
  } catch (e) { status(String(e.message)); }
}

async function init() {
  const names = await api("GET", "/api/maps/builtin");
  for (const n of names) { const o = document.createElement("option"); o.value = n; o.textContent = n; $("builtin").appendChild(o); }
  $("load").onclick = () => loadMap({ builtin: $("builtin").value }).catch((e) => status(e.message));
  $("upload").onclick = () => loadMap({ rndf: $("rndf").value }).catch((e) => status(e.message));
  $("simulate").onclick = simulate;
  $("scenario").oninput = () => { $("scenario").dataset.auto = "0"; };
  $("map").addEventListener("click", onClick);
  await loadMap({ builtin: names[0] });
}

init().catch((e) => status(String(e.message)));
