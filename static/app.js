// The telar viewer: wires the page's modules together and keeps the state
// of the session it shows. State for tests and the curious is on
// window.telar.
//
//   api.js          the REST client (and the tab's API token, if the
//                   server wants one: asked for here on a 401)
//   stream.js       the WebSocket stream (frame_codec.js: its binary frames)
//   controls.js     the page's inputs, mouse and keys, and what they send
//   drawing.js      what is drawn when: the 3D view (render.js, gl.js,
//                   region.js, lod.js), the charts, the colour bar

import { getSession, setToken, token } from "./api.js";
import { Stream } from "./stream.js";
import { Controls, fillPresets } from "./controls.js";
import { Drawing } from "./drawing.js";
import { ClothView } from "./render.js";
import { Runs } from "./runs.js";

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
  lastStep: -1,
  lastTime: 0,
  pinned: [],
  acks: [], // every ack and error answering our controls
  lastAck: null,
  lastDragTarget: null,
  errors: [],
};
window.telar = telar;

const ENDED = ["finished", "diverged", "stopped"];

let view;
let drawing;
let controls;
let stream = null;

function banner(text, kind = "error") {
  const b = $("banner");
  b.hidden = !text;
  b.textContent = text || "";
  b.className = kind;
}

// ---------------------------------------------------------------- auth

// What a refusal means, said plainly; on 401, ask for a token.
function refused({ status, error, retry }) {
  if (status === 401) {
    $("auth-why").textContent = token()
      ? `The server refused this token (${error.message}). Give another:`
      : "This server needs an API token (ask its operator, or run telar token create):";
    $("auth").hidden = false;
    $("token").focus();
    banner("");
    return;
  }
  if (status === 403) {
    banner(`Refused (403 ${error.code}): ${error.message}`);
  } else if (error.code === "rate_limited") {
    banner(`Too many requests: ${error.message}${retry ? ` (try again in ${retry} s)` : ""}`, "info");
  } else if (error.code === "quota_exceeded") {
    banner(`Over this token's quota ${error.field}: ${error.message}`);
  } else {
    banner(`Refused (429 ${error.code}): ${error.message}`);
  }
}

function setupAuth() {
  window.addEventListener("telar-refused", (ev) => refused(ev.detail));
  $("auth").addEventListener("submit", (ev) => {
    ev.preventDefault();
    const t = $("token").value.trim();
    if (!t) return;
    setToken(t);
    $("token").value = "";
    $("auth").hidden = true;
    banner("Token set for this tab.", "info");
    if (telar.sessionId) join(telar.sessionId);
    $("runs-refresh").click();
  });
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
  controls.joined(id);
  drawing.clear();
  banner("");
  if (stream) stream.close();
  stream = new Stream(id, {
    open: () => {
      telar.connected = true;
      banner("");
    },
    message: onMessage,
    frame: onFrame,
    badFrame: (e) => console.warn(`telar: skipped a frame: ${e.message}`),
    protocol: (m) => banner(`The server speaks stream protocol ${m.protocol}; this viewer knows 1.`),
    close: () => {
      telar.connected = false;
      renderStatus();
    },
    isEnded: () => ENDED.includes(telar.status),
    gone: (e) => banner(`Session ${id} does not exist (any more): ${e.message}`),
    refused: (e) => banner(`Cannot open the stream of ${id}: ${e.code}: ${e.message}`),
    retry: (wait, ev) => banner(`Connection lost (code ${ev.code}); reconnecting in ${(wait / 1000).toFixed(1)} s…`, "info"),
  }).connect();
  poll();
}

function onMessage(m) {
  switch (m.type) {
    case "hello": {
      telar.hello = m;
      noteStatus(m.status, null, m.step);
      telar.pinned = m.pinned;
      // A mesh has no grid: it lies as its vertices say.
      const g = m.spec.grid || { orientation: "horizontal", spacing: 0 };
      view.setup(m.grid.nx, m.grid.ny, m.triangles, m.pinned, g.orientation, g.spacing, m.spec.obstacles, m.extent);
      controls.hello(m);
      break;
    }
    case "observables":
      telar.lastObservables = m;
      drawing.observe(m);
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
      telar.acks.push(m);
      if (telar.acks.length > 200) telar.acks.shift();
      if (m.type === "ack") {
        telar.lastAck = m;
        if (m.status && m.status !== telar.status) {
          telar.status = m.status;
          renderStatus();
        }
      }
      controls.answer(m);
      break;
    case "applied":
    case "subscribed":
    default:
      break;
  }
}

// A decoded binary frame (frame_codec.js).
function onFrame(f) {
  if (!telar.hello || f.count !== view.n) return;
  // Queued and drawn on a later display frame, in order (frames.js).
  view.update(f.positions, f.strainEnergy, f.time);
  telar.framesReceived++;
  telar.lastStep = f.step;
  telar.lastTime = f.time;
}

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

// ---------------------------------------------------------------- status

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
  controls?.status(telar, s);
}

let pollTimer = null;
function poll() {
  clearInterval(pollTimer);
  const tick = async () => {
    const id = telar.sessionId;
    if (!id) return;
    try {
      const s = await getSession(id);
      if (id !== telar.sessionId) return;
      telar.session = s;
      if (ENDED.includes(s.status) && (telar.status !== s.status || (s.reason && !telar.reason))) {
        noteStatus(s.status, s.reason, s.step);
      }
    } catch (e) {
      if (e.code === "not_found") clearInterval(pollTimer);
    }
    renderStatus();
  };
  tick();
  pollTimer = setInterval(tick, 1000);
}

// ---------------------------------------------------------------- main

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
  drawing = new Drawing(
    view,
    { energy: $("chart-energy"), separation: $("chart-sep"), colorbar: $("colorbar-ramp"), colorbarHigh: $("cb-hi") },
    () => telar.framesDrawn++,
  );
  Object.defineProperty(telar, "fps", { get: () => drawing.fps, enumerable: true });
  controls = new Controls({ telar, view, stream: () => stream, join, banner });
  telar.screenOf = (k) => {
    const p = view.project(k);
    if (!p) return null;
    const r = $("gl").getBoundingClientRect();
    return [r.left + p[0], r.top + p[1]];
  };
  // Drop the stream as a network failure would (the viewer reconnects).
  telar.dropConnection = () => stream && stream.drop(4000, "dropped by telar.dropConnection");
  telar.setCanvasSize = (w, h) => {
    const c = $("gl");
    c.style.flex = "none";
    c.style.width = `${w}px`;
    c.style.height = `${h}px`;
    view.dirty = true;
  };
  controls.setup();
  setupAuth();
  new Runs({ telar, join, banner }).setup();
  renderStatus();
  drawing.start();
  const id = new URLSearchParams(location.search).get("session");
  if (id) {
    getSession(id)
      .then(() => join(id))
      .catch((e) => banner(`Cannot join session ${id}: ${e.code}: ${e.message}`));
  }
}

main();
