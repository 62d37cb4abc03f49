// ssti-plan web map: plain JS + SVG, no external resources. Talks to the service's JSON API.
// Map coordinates are the map's local frame in metres (x east, y north); the SVG user space is
// the same metres with y flipped (SVG y points down).
"use strict";
const $ = (id) => document.getElementById(id);
const SVG = "http://www.w3.org/2000/svg";
const state = {
  mapId: null, geom: null, start: null, goal: null, route: null, pick: "start",
  view: null, home: null, points: [], replay: null, frame: 0, playing: false, simId: null,
};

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

// ---- view: zoom, pan, scale bar -------------------------------------------------------------
const svgSize = () => { const r = $("map").getBoundingClientRect(); return [Math.max(r.width, 1), Math.max(r.height, 1)]; };
const mpp = () => state.view.w / svgSize()[0];  // metres per screen pixel

function setView(v) {
  const [cw, ch] = svgSize();
  state.view = { x: v.x, y: v.y, w: v.w, h: v.w * ch / cw };  // the element's aspect: no letterbox
  const s = state.view;
  $("map").setAttribute("viewBox", `${s.x} ${s.y} ${s.w} ${s.h}`);
  restyle();
  scaleBar();
}

function fitView() {
  const [x0, y0, x1, y1] = state.geom.bounds_m;
  const pad = 20 + 0.03 * Math.max(x1 - x0, y1 - y0);
  const [cw, ch] = svgSize();
  const w = Math.max(x1 - x0 + 2 * pad, (y1 - y0 + 2 * pad) * cw / ch, 50);
  const cx = (x0 + x1) / 2, cy = -(y0 + y1) / 2;
  setView({ x: cx - w / 2, y: cy - w * ch / cw / 2, w });
}

function zoomAt(factor, sx, sy) {  // factor > 1 zooms in, about screen point (sx, sy) in the svg
  const [cw, ch] = svgSize();
  const v = state.view;
  const w = Math.min(Math.max(v.w / factor, 5), 200000);
  const f = w / v.w;
  const ux = v.x + sx / cw * v.w, uy = v.y + sy / ch * v.h;
  setView({ x: ux - (ux - v.x) * f, y: uy - (uy - v.y) * f, w });
}

function zoomCentre(factor) { const [cw, ch] = svgSize(); zoomAt(factor, cw / 2, ch / 2); }

function scaleBar() {
  const m = mpp();
  const target = 120 * m;  // about 120 px
  const p = 10 ** Math.floor(Math.log10(target));
  const nice = [1, 2, 5, 10].map((k) => k * p).filter((l) => l <= target).pop() || p;
  $("scalebar-bar").style.width = `${nice / m}px`;
  $("scalebar-label").textContent = nice >= 1000 ? `${nice / 1000} km` : `${nice} m`;
  $("scalebar").dataset.metres = String(nice);
  $("scalebar").dataset.pixels = String(nice / m);
}

// marks and labels keep their size on screen: radii and fonts in pixels times metres/pixel
function restyle() {
  if (!state.view) return;
  const m = mpp();
  for (const c of document.querySelectorAll("#marks circle")) c.setAttribute("r", 4 * m);
  for (const c of document.querySelectorAll("#picks circle")) c.setAttribute("r", 7 * m);
  const dot = $("car-dot");  // the car stays visible when it is a few pixels long
  if (dot) dot.setAttribute("r", 5 * m);
  for (const t of document.querySelectorAll("#labels text")) {
    t.setAttribute("font-size", 12 * m);
    t.setAttribute("x", Number(t.dataset.x) + 5 * m);
    t.setAttribute("y", -Number(t.dataset.y) - 5 * m);
  }
}

// ---- the map --------------------------------------------------------------------------------
function draw(geom) {
  for (const id of ["zones", "lanes", "mlr", "route", "driven", "obstacles", "car-layer", "marks",
                    "labels", "picks"]) clear(id);
  for (const z of geom.zones) {
    const p = el("polygon", { class: "zone", points: pts(z.perimeter) }, $("zones"));
    el("title", {}, p).textContent = `zone ${z.id}`;
    for (const sp of z.spots) el("polyline", { class: "spot", points: pts(sp) }, $("zones"));
  }
  for (const l of geom.lanes) {
    // a Lanelet2 / CommonRoad lane between its real bounds, an RNDF lane at its width
    const p = l.left_bound_m && l.right_bound_m
      ? el("polygon", { class: "lane-area", points: pts([...l.left_bound_m, ...[...l.right_bound_m].reverse()]),
                        "data-lane": l.id }, $("lanes"))
      : el("polyline", { class: "lane", points: pts(l.xy), "stroke-width": l.width_m,
                         "data-lane": l.id }, $("lanes"));
    el("title", {}, p).textContent = `lane ${l.id}`;
  }
  for (const p of geom.stops) el("circle", { class: "stop", cx: p.x_m, cy: -p.y_m, r: 1 }, $("marks"));
  for (const p of geom.checkpoints) {
    const c = el("circle", { class: "checkpoint", cx: p.x_m, cy: -p.y_m, r: 1,
                             "data-checkpoint": p.checkpoint, "data-waypoint": p.id }, $("marks"));
    el("title", {}, c).textContent = `checkpoint ${p.checkpoint} (${p.id})`;
    const t = el("text", { class: "cp-label", "data-x": p.x_m, "data-y": p.y_m,
                           "data-checkpoint": p.checkpoint }, $("labels"));
    t.textContent = String(p.checkpoint);
  }
  // what a click snaps to: lane waypoints (start and goal) and checkpoints (goal)
  state.points = [];
  const onLane = new Set();
  for (const l of geom.lanes) {
    l.xy.forEach(([x, y], i) => {
      const id = l.waypoints[i];
      onLane.add(id);
      state.points.push({ id, x_m: x, y_m: y, lane: true, first: i === 0,
                          last: i === l.xy.length - 1 });
    });
  }
  for (const c of geom.checkpoints) {
    if (!onLane.has(c.id)) state.points.push({ id: c.id, x_m: c.x_m, y_m: c.y_m, lane: false });
  }
  fitView();
}

// the nearest lane waypoint (a goal: or checkpoint); among waypoints at the same place (a
// lanelet map joins lanes at one point) a start that is not its lane's last, a goal that is
// not its lane's first: as the service snaps a drive's points
function nearest(x, y, isStart) {
  let best = null, bd = Infinity;
  for (const n of state.points) {
    if (isStart && !n.lane) continue;
    const d = Math.hypot(n.x_m - x, n.y_m - y);
    if (d < bd) { bd = d; best = n; }
  }
  if (!best) return best;
  const end = (n) => (isStart ? n.last : n.first);
  if (!best.lane || !end(best)) return best;
  const tie = state.points.find((n) => n.lane && !end(n) &&
    Math.hypot(n.x_m - x, n.y_m - y) <= bd + 1e-3);
  return tie || best;
}

function setPickMode(mode) {
  state.pick = mode;
  $(`pick-mode-${mode}`).checked = true;
}

function drawPicks() {
  clear("picks");
  if (state.start) el("circle", { class: "pick-start", id: "pick-start", cx: state.start.x_m, cy: -state.start.y_m, r: 1 }, $("picks"));
  if (state.goal) el("circle", { class: "pick-goal", id: "pick-goal", cx: state.goal.x_m, cy: -state.goal.y_m, r: 1 }, $("picks"));
  $("start").textContent = state.start ? state.start.id : "-";
  $("goal").textContent = state.goal ? state.goal.id : "-";
  $("drive").disabled = !(state.start && state.goal && state.route);
  restyle();
}

async function planRoute() {
  clear("route"); clear("mlr");
  state.route = null;
  $("route-info").textContent = "";
  if (!state.start || !state.goal) { drawPicks(); return; }
  status("routing…");
  const doc = await api("POST", `/api/maps/${state.mapId}/mlr`, { start: state.start.id, goal: state.goal.id });
  if (!doc.route.ok) {
    $("route-info").textContent = `no route: ${doc.route.reason}`;
    status("no route");
    drawPicks();
    return;
  }
  for (const l of doc.lanes) {
    el("polyline", { class: `mlr-${l.role}`, points: pts(l.xy), "data-role": l.role }, $("mlr"));
  }
  el("polyline", { class: "route", id: "route-line", points: pts(doc.route.xy),
                   "data-nodes": doc.route.nodes.length }, $("route"));
  state.route = doc.route;
  $("route-info").textContent = `route ${doc.route.length_m.toFixed(1)} m, ` +
    `about ${doc.route.travel_time_s.toFixed(0)} s, ${doc.route.nodes.length} nodes, ` +
    `${doc.lanes.length} MLR lanes`;
  status("route drawn");
  drawPicks();
}

function svgPoint(evt) {
  const svg = $("map");
  const p = svg.createSVGPoint();
  p.x = evt.clientX; p.y = evt.clientY;
  const q = p.matrixTransform(svg.getScreenCTM().inverse());
  return [q.x, -q.y];
}

async function pickAt(evt) {
  if (!state.geom) return;
  const [x, y] = svgPoint(evt);
  const setStart = state.pick === "start" || evt.shiftKey;
  const n = nearest(x, y, setStart);
  if (!n) return;
  if (setStart) { state.start = n; setPickMode("goal"); } else state.goal = n;
  drawPicks();
  try { await planRoute(); } catch (e) { status(String(e.message)); }
}

// drag pans, a click without a drag picks, the wheel zooms about the cursor
function installPanZoom() {
  const svg = $("map");
  let down = null;
  svg.addEventListener("pointerdown", (e) => {
    if (e.button !== 0 || !state.view) return;
    down = { x: e.clientX, y: e.clientY, view: { ...state.view }, panned: false };
    svg.setPointerCapture(e.pointerId);
  });
  svg.addEventListener("pointermove", (e) => {
    if (!down) return;
    const dx = e.clientX - down.x, dy = e.clientY - down.y;
    if (!down.panned && Math.hypot(dx, dy) < 4) return;
    down.panned = true;
    svg.classList.add("panning");
    const m = down.view.w / svgSize()[0];
    setView({ x: down.view.x - dx * m, y: down.view.y - dy * m, w: down.view.w });
  });
  svg.addEventListener("pointerup", (e) => {
    if (!down) return;
    const was = down;
    down = null;
    svg.classList.remove("panning");
    if (!was.panned) pickAt(e);
  });
  svg.addEventListener("pointercancel", () => { down = null; svg.classList.remove("panning"); });
  svg.addEventListener("wheel", (e) => {
    if (!state.view) return;
    e.preventDefault();
    const r = svg.getBoundingClientRect();
    zoomAt(Math.exp(-e.deltaY * 0.0015), e.clientX - r.left, e.clientY - r.top);
  }, { passive: false });
  $("zoom-in").onclick = () => zoomCentre(1.5);
  $("zoom-out").onclick = () => zoomCentre(1 / 1.5);
  $("zoom-fit").onclick = () => fitView();
  window.addEventListener("resize", () => { if (state.view) setView(state.view); });
}

async function loadMap(body) {
  status("loading map…");
  const m = await api("POST", "/api/maps", body);
  state.mapId = m.id; state.start = null; state.goal = null; state.route = null;
  state.geom = await api("GET", `/api/maps/${m.id}/geometry`);
  draw(state.geom); setPickMode("start"); drawPicks(); resetSim();
  $("route-info").textContent = "";
  $("map").dataset.mapId = m.id;
  const fmt = { rndf: "RNDF", lanelet2: "Lanelet2", commonroad: "CommonRoad" }[m.format] || m.format;
  status(`map ${m.name}: ${m.lanes} lanes, ${m.checkpoints} checkpoints (${fmt})`);
  if (!$("scenario").value || $("scenario").dataset.auto === "1") {
    const cp = state.geom.checkpoints.length ? state.geom.checkpoints[0].checkpoint : 1;
    const none = state.geom.checkpoints.length ? "" :
      "# this map has no checkpoints: click a start and a goal, then 'drive this route'\n";
    $("scenario").value = `${none}name: web\nmap: ${m.id}\nmission: [${cp}, ${cp === 1 ? 2 : 1}]\n` +
      "end: {time_limit_s: 300}\n";
    $("scenario").dataset.auto = "1";
  }
}

// ---- simulations: live progress, outcome, replay ---------------------------------------------
function resetSim() {
  stopPlay();
  state.replay = null; state.simId = null;
  clear("driven"); clear("obstacles"); clear("car-layer");
  $("replay-box").hidden = true;
  $("sim-progress").value = 0;
  $("sim-progress").dataset.status = "";
  $("sim-progress-text").textContent = "";
  $("sim-info").textContent = "";
  $("sim-info").dataset.outcome = "";
}

function showProgress(doc, expectedS) {
  const p = doc.progress;
  const bar = $("sim-progress");
  bar.dataset.status = doc.status;
  bar.dataset.events = String(Number(bar.dataset.events || 0) + 1);
  if (doc.status === "running") bar.dataset.sawRunning = "1";
  let text = doc.status;
  if (p) {
    // a drive: against the route's travel time (the limit is twice that); else the limit
    const frac = p.done ? 1 : (expectedS ? Math.min(p.t_s / expectedS, 0.99) : p.fraction);
    bar.value = frac;
    text = `${doc.status}: ${p.t_s.toFixed(1)} s simulated of at most ${p.time_limit_s.toFixed(0)} s` +
      (expectedS ? ` (route about ${expectedS.toFixed(0)} s)` : "") +
      `, checkpoints ${p.checkpoints_reached}/${p.checkpoints_total}, ${p.behavior}`;
  }
  if (doc.status === "done") bar.value = 1;
  $("sim-progress-text").textContent = text;
}

function follow(simId, expectedS) {
  // the service's server-sent events; polling if the stream fails before the end
  return new Promise((resolve) => {
    let ended = false;
    const end = (doc) => { if (!ended) { ended = true; resolve(doc); } };
    const src = new EventSource(`/api/simulations/${simId}/events`);
    src.addEventListener("progress", (ev) => {
      const doc = JSON.parse(ev.data);
      showProgress(doc, expectedS);
      if (doc.status === "done" || doc.status === "failed") { src.close(); end(doc); }
    });
    src.onerror = async () => {
      src.close();
      while (!ended) {
        const st = await api("GET", `/api/simulations/${simId}`).catch(() => null);
        if (st) {
          showProgress(st, expectedS);
          if (st.status === "done" || st.status === "failed") { end(st); break; }
        }
        await new Promise((r) => setTimeout(r, 500));
      }
    };
  });
}

async function runSimulation(start, expectedS) {
  resetSim();
  $("sim-progress").dataset.events = "0";
  $("sim-progress").dataset.sawRunning = "";
  status("simulation queued…");
  const sim = await start();
  state.simId = sim.id;
  $("sim-progress").dataset.simId = sim.id;
  const fin = await follow(sim.id, expectedS);
  if (fin.status !== "done") {
    $("sim-info").textContent = `failed: ${fin.error}`;
    $("sim-info").dataset.outcome = "failed";
    status("simulation failed");
    return;
  }
  const st = await api("GET", `/api/simulations/${sim.id}`);
  const r = st.result;
  const path = await api("GET", `/api/simulations/${sim.id}/path`);
  clear("driven");
  el("polyline", { class: "driven", id: "driven-line", points: pts(path.xy) }, $("driven"));
  $("sim-info").textContent = `outcome ${r.outcome}: completed ${r.completed}, ` +
    `${r.checkpoints_reached.length} checkpoints, ${r.sim_time_s} s simulated ` +
    `(${r.wall_time_s} s wall), ${r.collisions} collisions, ${r.road_violations} road violations`;
  status(`simulation done: ${r.outcome}`);
  // the outcome mark comes last: whoever waits for it finds the replay ready too
  try { setupReplay(await api("GET", `/api/simulations/${sim.id}/replay`)); }
  finally { $("sim-info").dataset.outcome = r.outcome; }
}

async function drive() {
  if (!state.start || !state.goal) return;
  try {
    let expected = state.route ? state.route.travel_time_s : null;
    await runSimulation(async () => {
      const d = await api("POST", `/api/maps/${state.mapId}/drives`,
        { start: state.start.id, goal: state.goal.id });
      expected = d.route.travel_time_s;
      $("sim-progress-text").textContent = `drive ${d.start.id} -> ${d.goal.id} queued ` +
        `(checkpoint ${d.goal.checkpoint}, time limit ${d.time_limit_s.toFixed(0)} s)`;
      return d;
    }, expected);
  } catch (e) { status(String(e.message)); $("sim-info").textContent = String(e.message); }
}

async function simulate() {
  try {
    await runSimulation(() => api("POST", "/api/simulations",
      { scenario: $("scenario").value, images: false }), null);
  } catch (e) { status(String(e.message)); $("sim-info").textContent = String(e.message); }
}

function boxPoints(x, y, yaw, back, front, halfW) {  // a box about (x, y) heading yaw
  const c = Math.cos(yaw), s = Math.sin(yaw);
  return [[-back, -halfW], [front, -halfW], [front, halfW], [-back, halfW]]
    .map(([u, v]) => [x + u * c - v * s, y + u * s + v * c]);
}

function setupReplay(rp) {
  state.replay = rp;
  const n = rp.t_s.length;
  $("replay-box").hidden = n === 0;
  if (!n) return;
  const slider = $("replay");
  slider.max = String(n - 1);
  slider.value = String(n - 1);
  clear("events");
  for (const e of rp.events) {
    const li = document.createElement("li");
    const a = document.createElement("a");
    a.href = "#"; a.textContent = `${e.t_s.toFixed(1)} s ${e.kind} ${e.where}`;
    a.onclick = (ev) => { ev.preventDefault(); stopPlay(); showFrame(frameAt(e.t_s)); };
    li.appendChild(a); $("events").appendChild(li);
  }
  showFrame(n - 1);
}

function frameAt(t) {  // the last frame at or before t
  const ts = state.replay.t_s;
  let lo = 0, hi = ts.length - 1;
  while (lo < hi) { const mid = (lo + hi + 1) >> 1; if (ts[mid] <= t) lo = mid; else hi = mid - 1; }
  return lo;
}

function showFrame(i) {
  const rp = state.replay;
  if (!rp) return;
  i = Math.max(0, Math.min(rp.t_s.length - 1, i));
  state.frame = i;
  $("replay").value = String(i);
  const [x, y, yaw, v] = rp.pose[i];
  const veh = rp.vehicle;
  clear("car-layer");
  const car = el("polygon", { id: "car", class: `car gear${rp.gear[i]}`,
    points: pts(boxPoints(x, y, yaw, veh.rear_overhang_m, veh.length_m - veh.rear_overhang_m, veh.width_m / 2)),
    "data-x": x, "data-y": y, "data-frame": i }, $("car-layer"));
  el("title", {}, car).textContent = `car at ${rp.t_s[i].toFixed(1)} s`;
  el("circle", { id: "car-dot", class: "car-dot", cx: x, cy: -y, r: 5 * mpp() }, $("car-layer"));
  if ($("follow-car").checked) {  // pan so that the car stays in the middle half of the view
    const vw = state.view, ux = x, uy = -y;
    if (ux < vw.x + vw.w / 4 || ux > vw.x + 3 * vw.w / 4 || uy < vw.y + vw.h / 4 || uy > vw.y + 3 * vw.h / 4) {
      setView({ x: ux - vw.w / 2, y: uy - vw.h / 2, w: vw.w });
    }
  }
  clear("obstacles");
  for (const [k, ox, oy, oyaw, len, wid] of rp.obstacles[i]) {
    const o = el("polygon", { class: "obstacle", points: pts(boxPoints(ox, oy, oyaw, len / 2, len / 2, wid / 2)),
                              "data-id": rp.obstacle_ids[k] }, $("obstacles"));
    el("title", {}, o).textContent = rp.obstacle_ids[k];
  }
  const gear = { 1: "D", "-1": "R", 0: "P" }[rp.gear[i]] || "?";
  $("clock").textContent = `t = ${rp.t_s[i].toFixed(1)} s of ${rp.t_s[rp.t_s.length - 1].toFixed(1)} s, ` +
    `${v.toFixed(1)} m/s, gear ${gear}, ${rp.behavior[i]}, ${rp.obstacles[i].length} obstacles`;
}

function stopPlay() { state.playing = false; if ($("play")) $("play").textContent = "play"; }

function play() {
  const rp = state.replay;
  if (!rp) return;
  if (state.playing) { stopPlay(); return; }
  if (state.frame >= rp.t_s.length - 1) showFrame(0);
  state.playing = true;
  $("play").textContent = "pause";
  let simT = rp.t_s[state.frame];
  let last = performance.now();
  const tick = (now) => {
    if (!state.playing || state.replay !== rp) return;
    simT += (now - last) / 1000 * Number($("play-speed").value);
    last = now;
    const i = frameAt(simT);
    showFrame(i);
    if (i >= rp.t_s.length - 1) { stopPlay(); return; }
    requestAnimationFrame(tick);
  };
  requestAnimationFrame(tick);
}

async function init() {
  installPanZoom();
  const names = await api("GET", "/api/maps/builtin");
  for (const n of names) { const o = document.createElement("option"); o.value = n; o.textContent = n; $("builtin").appendChild(o); }
  $("load").onclick = () => loadMap({ builtin: $("builtin").value }).catch((e) => status(e.message));
  // a file or pasted text: RNDF, Lanelet2 OSM or CommonRoad XML, the service tells them apart
  $("upload").onclick = () => loadMap({ text: $("rndf").value }).catch((e) => status(e.message));
  $("map-file").onchange = async () => {
    const f = $("map-file").files[0];
    if (!f) return;
    try { await loadMap({ text: await f.text(), name: f.name.slice(-128) }); } catch (e) { status(e.message); }
  };
  $("simulate").onclick = simulate;
  $("drive").onclick = drive;
  $("play").onclick = play;
  $("replay").oninput = () => { stopPlay(); showFrame(Number($("replay").value)); };
  $("clear-picks").onclick = () => { state.start = null; state.goal = null; setPickMode("start"); planRoute(); };
  for (const r of document.querySelectorAll("input[name=pick]")) r.onchange = () => setPickMode(r.value);
  $("scenario").oninput = () => { $("scenario").dataset.auto = "0"; };
  await loadMap({ builtin: names[0] });
}

init().catch((e) => status(String(e.message)));
