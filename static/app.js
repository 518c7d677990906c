// The telar viewer: start or join a session, draw its stream, control it.
// State for tests and the curious is on window.telar.

import { PRESETS } from "./presets.js";
import { afterFrame, ClothView, coolWarm } from "./render.js";
import { Chart, fmt } from "./charts.js";

const $ = (id) => document.getElementById(id);

const telar = {
  sessionId: null,
  session: null, // the last GET /api/v1/sessions/{id}
  hello: null,
  connected: false,
  status: null,
  reason: null,
  framesReceived: 0,
  framesDrawn: 0,
  fps: 0,
  lastStep: -1,
  lastTime: 0,
  pinned: [],
  acks: [], // every ack and error answering our controls
  lastAck: null,
  lastDragTarget: null,
  errors: [],
};
window.telar = telar;

let view;
let ws = null;
let wsGen = 0;
let retry = 0;
let nextId = 1;
const pending = new Map(); // id -> list item

// ---------------------------------------------------------------- messages

function banner(text, kind = "error") {
  const b = $("banner");
  b.hidden = !text;
  b.textContent = text || "";
  b.className = kind;
}

function clearFieldErrors() {
  for (const el of document.querySelectorAll(".field-error")) el.textContent = "";
  for (const el of document.querySelectorAll(".bad")) el.classList.remove("bad");
}

// Show a server error beside the field it names (error.field).
function showApiError(err, fallback = "err-spec") {
  const field = err.field || "";
  const text = `${err.code || "error"}: ${err.message || "failed"}`;
  let box = fallback;
  let input = null;
  if (field === "speed") [box, input] = ["err-speed", $("speed")];
  else if (field === "fps") [box, input] = ["err-fps", $("fps")];
  else if (field.startsWith("spec") || field === "body" || !field) {
    box = "err-spec";
    input = $("spec");
    selectJsonKey(field);
  }
  $(box).textContent = field ? `${field}: ${text}` : text;
  if (input) input.classList.add("bad");
}

// Put the textarea's selection on the key that `field` (spec.grid.nx) names.
function selectJsonKey(field) {
  const parts = field.split(".").slice(1);
  if (!parts.length) return;
  const ta = $("spec");
  const text = ta.value;
  let at = 0;
  for (const p of parts) {
    const key = p.replace(/\[\d+\]$/, "");
    const k = text.indexOf(`"${key}"`, at);
    if (k < 0) return;
    at = k;
  }
  const key = parts[parts.length - 1].replace(/\[\d+\]$/, "");
  ta.setSelectionRange(at, at + key.length + 2);
}

async function api(method, path, body) {
  const opts = { method, headers: {} };
  if (body !== undefined) {
    opts.headers["Content-Type"] = "application/json";
    opts.body = JSON.stringify(body);
  }
  let res;
  try {
    res = await fetch(path, opts);
  } catch (e) {
    throw { code: "network", message: `cannot reach the server (${e.message})` };
  }
  const text = await res.text();
  let json = null;
  try {
    json = text ? JSON.parse(text) : null;
  } catch {
    throw { code: "bad_response", message: `HTTP ${res.status}: ${text.slice(0, 200)}` };
  }
  if (!res.ok) throw (json && json.error) || { code: `http_${res.status}`, message: text };
  return json;
}

// ---------------------------------------------------------------- start

function fillPresets() {
  const sel = $("preset");
  for (const p of PRESETS) {
    const o = document.createElement("option");
    o.value = p.id;
    o.textContent = p.label;
    sel.append(o);
  }
  const show = () => {
    const p = PRESETS.find((q) => q.id === sel.value);
    const spec = structuredClone(p.spec);
    // Implicit Euler (Baraff & Witkin) and BDF2 (Choi & Ko) are stable at
    // any step the server allows for them; 10 ms is 10 to 20 times the
    // presets' explicit steps. Implicit Euler's own damping, first order in
    // dt, makes motion die out sooner; BDF2's is far smaller.
    const method = $("integrator").value;
    if (method === "implicit_euler" || method === "bdf2") spec.integrator = { method, dt: 0.01 };
    $("spec").value = JSON.stringify(spec, null, 2);
    clearFieldErrors();
  };
  sel.addEventListener("change", show);
  $("integrator").addEventListener("change", show);
  show();
}

async function create(spec, speed, fps) {
  clearFieldErrors();
  const s = await api("POST", "/api/v1/sessions", { spec, mode: "realtime", speed, fps });
  join(s.id);
  return s;
}

async function onCreate(ev) {
  ev.preventDefault();
  let spec;
  try {
    spec = JSON.parse($("spec").value);
  } catch (e) {
    clearFieldErrors();
    showApiError({ code: "malformed_json", message: e.message, field: "spec" });
    return;
  }
  const speed = Number($("speed").value);
  const fps = Number($("fps").value);
  $("create").disabled = true;
  try {
    await create(spec, speed, fps);
  } catch (e) {
    showApiError(e);
  } finally {
    $("create").disabled = false;
  }
}

async function onRecreate() {
  $("err-recreate").textContent = "";
  const spec = telar.hello && telar.hello.spec;
  if (!spec) return;
  const fps = telar.session ? telar.session.fps : 60;
  try {
    const old = telar.sessionId;
    await create(spec, Number($("speed-new").value), fps);
    api("DELETE", `/api/v1/sessions/${old}`).catch(() => {});
  } catch (e) {
    $("err-recreate").textContent = `${e.field ? e.field + ": " : ""}${e.code}: ${e.message}`;
  }
}

// ---------------------------------------------------------------- session

function join(id) {
  telar.sessionId = id;
  telar.hello = null;
  telar.status = null;
  telar.reason = null;
  telar.lastStep = -1;
  const url = new URL(location.href);
  url.searchParams.set("session", id);
  history.replaceState(null, "", url);
  $("join-id").value = id;
  $("acks").textContent = "";
  pending.clear();
  energy.clear();
  sep.clear();
  banner("");
  retry = 0;
  connect();
  poll();
}

function connect() {
  if (ws) {
    ws.onclose = null;
    ws.close();
  }
  const gen = ++wsGen;
  const id = telar.sessionId;
  const proto = location.protocol === "https:" ? "wss:" : "ws:";
  const sock = new WebSocket(`${proto}//${location.host}/api/v1/sessions/${encodeURIComponent(id)}/stream`);
  sock.binaryType = "arraybuffer";
  ws = sock;
  sock.onopen = () => {
    if (gen !== wsGen) return;
    telar.connected = true;
    retry = 0;
    banner("");
    sock.send(JSON.stringify({ type: "subscribe", fields: ["positions", "strain_energy", "observables"] }));
  };
  sock.onmessage = (ev) => {
    if (gen !== wsGen) return;
    if (typeof ev.data === "string") onText(JSON.parse(ev.data));
    else onFrame(ev.data);
  };
  sock.onclose = async (ev) => {
    if (gen !== wsGen) return;
    telar.connected = false;
    const ended = ENDED.includes(telar.status);
    if (ended && ev.code === 1000) {
      renderStatus();
      return;
    }
    // Tell a gone session from a dropped connection.
    try {
      await api("GET", `/api/v1/sessions/${encodeURIComponent(id)}`);
    } catch (e) {
      if (e.code === "not_found") {
        banner(`Session ${id} does not exist (any more): ${e.message}`);
        return;
      }
    }
    const wait = Math.min(5000, 300 * 2 ** retry++);
    banner(`Connection lost (code ${ev.code}); reconnecting in ${(wait / 1000).toFixed(1)} s…`, "info");
    setTimeout(() => gen === wsGen && connect(), wait);
  };
}

function onText(m) {
  switch (m.type) {
    case "hello": {
      if (m.protocol !== 1) {
        banner(`The server speaks stream protocol ${m.protocol}; this viewer knows 1.`);
        ws.close();
        return;
      }
      telar.hello = m;
      noteStatus(m.status, null, m.step);
      telar.pinned = m.pinned;
      const g = m.spec.grid;
      view.setup(m.grid.nx, m.grid.ny, m.triangles, m.pinned, g.orientation, g.spacing, m.spec.obstacles);
      const gusts = !!(m.spec.wind && m.spec.wind.gusts);
      $("gusts").disabled = !gusts;
      $("gusts").checked = gusts;
      $("gusts-note").textContent = gusts ? "" : "(this spec has no gusts)";
      const w = m.spec.wind || {};
      if (w.viscosity > 0) $("wind-visc").value = w.viscosity;
      const v = w.velocity || [0, 0, 0];
      const sp = Math.hypot(v[0], v[2]);
      $("wind-speed").value = sp;
      $("wind-dir").value = ((Math.atan2(v[2], v[0]) * 180) / Math.PI + 360) % 360;
      windLabels();
      break;
    }
    case "observables":
      telar.lastObservables = m;
      energy.push(m.time, [m.kinetic, m.elastic, m.gravitational, m.mechanical]);
      sep.push(m.time, [m.mean_separation]);
      break;
    case "status":
      noteStatus(m.status, m.reason, m.step);
      break;
    case "pinned":
      telar.pinned = m.pinned;
      view.setPinned(m.pinned);
      break;
    case "topology":
      telar.triangles = m.triangles.length / 3;
      telar.brokenSprings = m.broken_springs;
      view.setTriangles(m.triangles);
      telar.drawnTriangles = view.drawing.tri.length / 3;
      break;
    case "ack":
    case "error":
      answer(m);
      break;
    case "applied":
    case "subscribed":
    default:
      break;
  }
}

function onFrame(buf) {
  const dv = new DataView(buf);
  const magic = String.fromCharCode(dv.getUint8(0), dv.getUint8(1), dv.getUint8(2), dv.getUint8(3));
  if (magic !== "TLRF" || dv.getUint16(4, true) !== 1) {
    console.warn("telar: skipped a frame of unknown format");
    return;
  }
  if (!telar.hello) return;
  const fields = dv.getUint16(6, true);
  const step = Number(dv.getBigUint64(8, true));
  const time = dv.getFloat64(16, true);
  const n = dv.getUint32(24, true);
  if (n !== view.n) return;
  let off = 28;
  let pos = null;
  let strain = null;
  if (fields & 1) {
    pos = new Float32Array(buf, off, 3 * n);
    off += 12 * n;
  }
  if (fields & 2) strain = new Float32Array(buf, off, n);
  // Queued and drawn on a later display frame, in order (frames.js).
  view.update(pos, strain, time);
  telar.framesReceived++;
  telar.lastStep = step;
  telar.lastTime = time;
}

// ---------------------------------------------------------------- control

const OP_TEXT = {
  wind: (c) => `wind ${c.velocity ? "[" + c.velocity.map((x) => x.toFixed(2)).join(", ") + "] m/s" : ""}${c.gusts !== undefined ? " gusts " + (c.gusts ? "on" : "off") : ""}`,
  pin: (c) => `pin (${c.i}, ${c.j})`,
  unpin: (c) => `unpin (${c.i}, ${c.j})`,
  drag: (c) => `drag (${c.i}, ${c.j})`,
  release: (c) => `release (${c.i}, ${c.j})`,
};

function send(control, { log = true } = {}) {
  if (!ws || ws.readyState !== WebSocket.OPEN) {
    banner("Not connected: the change was not sent.", "info");
    return null;
  }
  const id = nextId++;
  ws.send(JSON.stringify({ type: "control", id, control }));
  if (log) {
    const li = document.createElement("li");
    li.className = "pending";
    li.dataset.id = id;
    li.dataset.op = control.op;
    li.textContent = `#${id} ${(OP_TEXT[control.op] || (() => control.op))(control)}: sent…`;
    $("acks").prepend(li);
    while ($("acks").children.length > 50) $("acks").lastChild.remove();
    pending.set(id, li);
  }
  return id;
}

function answer(m) {
  telar.acks.push(m);
  if (telar.acks.length > 200) telar.acks.shift();
  if (m.type === "ack") {
    telar.lastAck = m;
    if (m.status && m.status !== telar.status) {
      telar.status = m.status;
      renderStatus();
    }
  }
  const li = pending.get(m.id);
  if (m.type === "error" && !li) {
    banner(`Server: ${m.code}: ${m.message}`, "info");
    return;
  }
  if (!li) return;
  pending.delete(m.id);
  if (m.type === "ack") {
    li.className = "applied";
    li.dataset.state = "applied";
    li.textContent = li.textContent.replace(/sent…$/, `applied at step ${m.step}`);
  } else {
    li.className = "failed";
    li.dataset.state = "failed";
    li.textContent = li.textContent.replace(/sent…$/, `refused: ${m.code}: ${m.message}`);
  }
}

const ENDED = ["finished", "diverged", "stopped"];

// A status from hello, a status message or a poll; an ended one gets a banner.
function noteStatus(status, reason, step) {
  telar.status = status;
  if (reason) telar.reason = reason;
  if (status === "diverged") {
    banner(`The simulation DIVERGED${step != null ? " at step " + step : ""}: ${telar.reason || "(reason not known yet)"}`);
  } else if (status === "stopped" || status === "finished") {
    banner(`The session has ${status}${telar.reason ? ": " + telar.reason : ""}.`, "info");
  }
  renderStatus();
}

function togglePause() {
  send({ op: telar.status === "paused" ? "resume" : "pause" });
}

function windLabels() {
  $("wind-dir-out").textContent = `${Math.round($("wind-dir").value)}°`;
  $("wind-speed-out").textContent = `${$("wind-speed").value} m/s`;
}

function applyWind() {
  const a = (Number($("wind-dir").value) * Math.PI) / 180;
  const s = Number($("wind-speed").value);
  const c = { op: "wind", velocity: [s * Math.cos(a), 0, s * Math.sin(a)], viscosity: Number($("wind-visc").value) };
  if (!$("gusts").disabled) c.gusts = $("gusts").checked;
  send(c);
}

// ---------------------------------------------------------------- mouse

function setupMouse() {
  const c = $("gl");
  let mode = null; // orbit, pan, drag, click
  let last = null;
  let start = null;
  let dragged = -1;
  let dragDepth = null;
  let lastDragSent = 0;
  let moved = false;
  const ij = (k) => ({ i: k % view.nx, j: Math.floor(k / view.nx) });
  const local = (ev) => {
    const r = c.getBoundingClientRect();
    return [ev.clientX - r.left, ev.clientY - r.top];
  };
  c.addEventListener("contextmenu", (ev) => ev.preventDefault());
  c.addEventListener("pointerdown", (ev) => {
    c.focus();
    c.setPointerCapture(ev.pointerId);
    const p = local(ev);
    last = p;
    start = p;
    moved = false;
    if (ev.button === 2 || (ev.button === 0 && ev.shiftKey)) mode = "pan";
    else if (ev.button === 0 && (ev.ctrlKey || $("mode-drag").checked)) {
      const k = view.n ? view.pick(p[0], p[1]) : -1;
      if (k >= 0) {
        mode = "drag";
        dragged = k;
        dragDepth = [view.positions[3 * k], view.positions[3 * k + 1], view.positions[3 * k + 2]];
      } else mode = "orbit";
    } else if (ev.button === 0) mode = "orbit";
    else mode = null;
  });
  c.addEventListener("pointermove", (ev) => {
    if (!mode) return;
    const p = local(ev);
    const dx = p[0] - last[0], dy = p[1] - last[1];
    last = p;
    if (Math.hypot(p[0] - start[0], p[1] - start[1]) > 4) moved = true;
    if (mode === "orbit" && moved) view.orbit(dx, dy);
    else if (mode === "pan") view.pan(dx, dy);
    else if (mode === "drag" && moved) {
      const now = performance.now();
      if (now - lastDragSent > 40) {
        lastDragSent = now;
        const target = view.unproject(p[0], p[1], dragDepth);
        telar.lastDragTarget = { index: dragged, target };
        send({ op: "drag", ...ij(dragged), target }, { log: false });
      }
    }
  });
  const up = (ev) => {
    if (!mode) return;
    const p = local(ev);
    if (mode === "drag") {
      if (moved) {
        const target = view.unproject(p[0], p[1], dragDepth);
        telar.lastDragTarget = { index: dragged, target };
        send({ op: "drag", ...ij(dragged), target });
      }
      send({ op: "release", ...ij(dragged) });
      dragged = -1;
    } else if (mode === "orbit" && !moved && view.n) {
      const k = view.pick(p[0], p[1]);
      telar.lastClickPick = k;
      if (k >= 0) send({ op: telar.pinned.includes(k) ? "unpin" : "pin", ...ij(k) });
    }
    mode = null;
  };
  c.addEventListener("pointerup", up);
  c.addEventListener("pointercancel", () => (mode = null));
  c.addEventListener(
    "wheel",
    (ev) => {
      ev.preventDefault();
      view.zoom(ev.deltaY);
    },
    { passive: false },
  );
}

function setupKeys() {
  document.addEventListener("keydown", (ev) => {
    const t = ev.target;
    if (t && (t.tagName === "INPUT" || t.tagName === "TEXTAREA" || t.tagName === "SELECT")) return;
    if (ev.ctrlKey || ev.metaKey || ev.altKey) return;
    if (ev.key === " ") {
      ev.preventDefault();
      togglePause();
    } else if (ev.key === "r") send({ op: "reset" });
    else if (ev.key === "v") view.resetView();
    else if (ev.key === "p") $("show-particles").click();
    else if (ev.key === "s") $("show-springs").click();
  });
}

// ---------------------------------------------------------------- status

const drawTimes = [];

function renderStatus() {
  const s = telar.session;
  const parts = [];
  if (!telar.sessionId) parts.push("no session");
  else {
    parts.push(`session ${telar.sessionId}`);
    parts.push(`t = ${telar.lastTime.toFixed(3)} s`);
    parts.push(`step ${Math.max(0, telar.lastStep)}`);
    if (s) parts.push(`realtime ×${s.realtime_factor.toFixed(2)}`);
    const g = view?.drawing;
    parts.push(`${telar.fps.toFixed(0)} fps drawn${g?.simplified ? ` (simplified mesh, ${g.trianglesDrawn} triangles)` : ""}`);
    parts.push(`${telar.status || "connecting"}${telar.connected ? "" : " (not connected)"}`);
  }
  $("status-line").textContent = parts.join(" · ");
  $("pause").textContent = telar.status === "paused" ? "Resume" : "Pause";
  $("speed-now").textContent = s ? String(s.speed) : "–";
}

let pollTimer = null;
function poll() {
  clearInterval(pollTimer);
  const tick = async () => {
    const id = telar.sessionId;
    if (!id) return;
    try {
      const s = await api("GET", `/api/v1/sessions/${encodeURIComponent(id)}`);
      if (id !== telar.sessionId) return;
      telar.session = s;
      if (ENDED.includes(s.status) && (telar.status !== s.status || (s.reason && !telar.reason))) {
        noteStatus(s.status, s.reason, s.step);
      }
      $("speed-new").value = $("speed-new").value || s.speed;
    } catch (e) {
      if (e.code === "not_found") clearInterval(pollTimer);
    }
    renderStatus();
  };
  tick();
  pollTimer = setInterval(tick, 1000);
}

function colorbar() {
  const cb = $("colorbar-ramp");
  const g = cb.getContext("2d");
  for (let x = 0; x < cb.width; x++) {
    const [r, gg, b] = coolWarm(x / (cb.width - 1));
    g.fillStyle = `rgb(${r},${gg},${b})`;
    g.fillRect(x, 0, 1, cb.height);
  }
}

// The charts and the colour bar's label change at most CHART_HZ times a
// second: a redrawn chart is page area the compositor has to redraw, and at
// the cloth's 60 frames a second that competes with the 3D view. They are
// drawn in a task of their own, not in the display frame's callback, where
// a few milliseconds of path stroking in software would hold that frame up.
const CHART_HZ = 10;
let lastCharts = -Infinity;
let chartsDue = false;
let cbText = "";

function drawCharts() {
  chartsDue = false;
  energy.draw();
  sep.draw();
  const text = `${fmt(view.range[1])} J`;
  if (text !== cbText) $("cb-hi").textContent = cbText = text;
}

function loop(now) {
  view.tick();
  while (drawTimes.length && drawTimes[0] < now - 1000) drawTimes.shift();
  telar.fps = drawTimes.length;
  if (now - lastCharts >= 1000 / CHART_HZ - 1 && !chartsDue) {
    lastCharts = now;
    chartsDue = true;
    afterFrame(drawCharts, "user-visible");
  }
  requestAnimationFrame(loop);
}

// ---------------------------------------------------------------- main

const energy = new Chart($("chart-energy"), "energy", "J", [
  { key: "kinetic", label: "kinetic", color: "#4fc3f7" },
  { key: "elastic", label: "elastic", color: "#ffb74d" },
  { key: "gravitational", label: "gravitational", color: "#81c784" },
  { key: "mechanical", label: "total", color: "#eeeeee" },
]);
const sep = new Chart($("chart-sep"), "mean separation", "m", [{ key: "mean_separation", label: "mean separation", color: "#ce93d8" }]);

function main() {
  fillPresets();
  try {
    view = new ClothView($("gl"), $("gl-canvas"));
  } catch (e) {
    banner(`Cannot draw: ${e.message}`);
    console.error(e);
    return;
  }
  telar.view = view;
  view.onDrawn = () => {
    telar.framesDrawn++;
    drawTimes.push(performance.now());
  };
  telar.screenOf = (k) => {
    const p = view.project(k);
    if (!p) return null;
    const r = $("gl").getBoundingClientRect();
    return [r.left + p[0], r.top + p[1]];
  };
  // Drop the stream as a network failure would (the viewer reconnects).
  telar.dropConnection = () => ws && ws.close(4000, "dropped by telar.dropConnection");
  telar.setCanvasSize = (w, h) => {
    const c = $("gl");
    c.style.flex = "none";
    c.style.width = `${w}px`;
    c.style.height = `${h}px`;
    view.dirty = true;
  };
  colorbar();
  $("create-form").addEventListener("submit", onCreate);
  $("join-form").addEventListener("submit", (ev) => {
    ev.preventDefault();
    $("err-join").textContent = "";
    const id = $("join-id").value.trim();
    if (!id) return;
    api("GET", `/api/v1/sessions/${encodeURIComponent(id)}`)
      .then(() => join(id))
      .catch((e) => ($("err-join").textContent = `${e.code}: ${e.message}`));
  });
  $("pause").addEventListener("click", togglePause);
  $("reset").addEventListener("click", () => send({ op: "reset" }));
  $("reset-view").addEventListener("click", () => view.resetView());
  $("wind-dir").addEventListener("input", windLabels);
  $("wind-speed").addEventListener("input", windLabels);
  $("wind-apply").addEventListener("click", applyWind);
  $("gusts").addEventListener("change", applyWind);
  $("recreate").addEventListener("click", onRecreate);
  $("show-particles").addEventListener("change", (e) => ((view.showParticles = e.target.checked), (view.dirty = true)));
  $("show-springs").addEventListener("change", (e) => ((view.showSprings = e.target.checked), (view.dirty = true)));
  $("full-detail").addEventListener("change", (e) => ((view.fullDetail = e.target.checked), (view.dirty = true)));
  setupMouse();
  setupKeys();
  renderStatus();
  requestAnimationFrame(loop);
  const id = new URLSearchParams(location.search).get("session");
  if (id) {
    api("GET", `/api/v1/sessions/${encodeURIComponent(id)}`)
      .then(() => join(id))
      .catch((e) => banner(`Cannot join session ${id}: ${e.code}: ${e.message}`));
  }
}

main();
