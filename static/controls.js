// The page's inputs and what they do: the start form (presets, create,
// join, recreate) with the server's errors beside their fields, the control
// panel (pause, reset, wind, overlays), the mouse and the keys on the 3D
// view, and the list of changes sent with their answers.

import { PRESETS } from "./presets.js";
import { createSession, deleteSession, getSession } from "./api.js";

const $ = (id) => document.getElementById(id);

// The presets into the start form's menu; choosing one (or an integrator)
// puts its spec into the editor.
export function fillPresets() {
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

// A grid's particle by its (i, j); a mesh's (its particles in one row of
// the stream's grid, j always 0) by its vertex number.
const at = (c, mesh) => (mesh ? `vertex ${c.i}` : `(${c.i}, ${c.j})`);

const OP_TEXT = {
  wind: (c) => `wind ${c.velocity ? "[" + c.velocity.map((x) => x.toFixed(2)).join(", ") + "] m/s" : ""}${c.gusts !== undefined ? " gusts " + (c.gusts ? "on" : "off") : ""}`,
  pin: (c, mesh) => `pin ${at(c, mesh)}`,
  unpin: (c, mesh) => `unpin ${at(c, mesh)}`,
  drag: (c, mesh) => `drag ${at(c, mesh)}`,
  release: (c, mesh) => `release ${at(c, mesh)}`,
};

export class Controls {
  // `app` gives what the controls act on: `telar` (the viewer's state),
  // `view` (the ClothView), `stream()` (the Stream now, or null),
  // `join(id)`, `banner(text, kind)`.
  constructor(app) {
    this.app = app;
    this.telar = app.telar;
    this.view = app.view;
    this.pending = new Map(); // control id -> its list item
  }

  setup() {
    const view = this.view;
    $("create-form").addEventListener("submit", (ev) => this.onCreate(ev));
    $("join-form").addEventListener("submit", (ev) => {
      ev.preventDefault();
      $("err-join").textContent = "";
      const id = $("join-id").value.trim();
      if (!id) return;
      getSession(id)
        .then(() => this.app.join(id))
        .catch((e) => ($("err-join").textContent = `${e.code}: ${e.message}`));
    });
    $("pause").addEventListener("click", () => this.togglePause());
    $("reset").addEventListener("click", () => this.send({ op: "reset" }));
    $("reset-view").addEventListener("click", () => view.resetView());
    $("wind-dir").addEventListener("input", windLabels);
    $("wind-speed").addEventListener("input", windLabels);
    $("wind-apply").addEventListener("click", () => this.applyWind());
    $("gusts").addEventListener("change", () => this.applyWind());
    $("recreate").addEventListener("click", () => this.onRecreate());
    $("show-particles").addEventListener("change", (e) => ((view.showParticles = e.target.checked), (view.dirty = true)));
    $("show-springs").addEventListener("change", (e) => ((view.showSprings = e.target.checked), (view.dirty = true)));
    $("full-detail").addEventListener("change", (e) => ((view.fullDetail = e.target.checked), (view.dirty = true)));
    this.setupMouse();
    this.setupKeys();
  }

  // ------------------------------------------------------------ start

  async create(spec, speed, fps) {
    clearFieldErrors();
    const s = await createSession({ spec, mode: "realtime", speed, fps });
    this.app.join(s.id);
    return s;
  }

  async onCreate(ev) {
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
      await this.create(spec, speed, fps);
    } catch (e) {
      showApiError(e);
    } finally {
      $("create").disabled = false;
    }
  }

  async onRecreate() {
    const telar = this.telar;
    $("err-recreate").textContent = "";
    const spec = telar.hello && telar.hello.spec;
    if (!spec) return;
    const fps = telar.session ? telar.session.fps : 60;
    try {
      const old = telar.sessionId;
      await this.create(spec, Number($("speed-new").value), fps);
      deleteSession(old).catch(() => {});
    } catch (e) {
      $("err-recreate").textContent = `${e.field ? e.field + ": " : ""}${e.code}: ${e.message}`;
    }
  }

  // A session joined: its changes are not ours to list.
  joined(id) {
    $("join-id").value = id;
    $("acks").textContent = "";
    this.pending.clear();
  }

  // The wind inputs as the spec of `hello` sets them.
  hello(m) {
    const gusts = !!(m.spec.wind && m.spec.wind.gusts);
    $("gusts").disabled = !gusts;
    $("gusts").checked = gusts;
    $("gusts-note").textContent = gusts ? "" : "(this spec has no gusts)";
    const w = m.spec.wind || {};
    if (w.viscosity > 0) $("wind-visc").value = w.viscosity;
    const v = w.velocity || [0, 0, 0];
    $("wind-speed").value = Math.hypot(v[0], v[2]);
    $("wind-dir").value = ((Math.atan2(v[2], v[0]) * 180) / Math.PI + 360) % 360;
    windLabels();
  }

  // The status line's parts that are controls.
  status(telar, session) {
    $("pause").textContent = telar.status === "paused" ? "Resume" : "Pause";
    $("speed-now").textContent = session ? String(session.speed) : "–";
    if (session) $("speed-new").value = $("speed-new").value || session.speed;
  }

  // ------------------------------------------------------------ control

  // Send a control operation, listed (unless `log` is false) until its
  // answer comes; its id, or null when not connected.
  send(control, { log = true } = {}) {
    const stream = this.app.stream();
    const id = stream ? stream.control(control) : null;
    if (id === null) {
      this.app.banner("Not connected: the change was not sent.", "info");
      return null;
    }
    if (log) {
      const li = document.createElement("li");
      li.className = "pending";
      li.dataset.id = id;
      li.dataset.op = control.op;
      li.textContent = `#${id} ${(OP_TEXT[control.op] || (() => control.op))(control, Boolean(this.telar.hello?.spec?.mesh))}: sent…`;
      $("acks").prepend(li);
      while ($("acks").children.length > 50) $("acks").lastChild.remove();
      this.pending.set(id, li);
    }
    return id;
  }

  // An `ack` or `error` from the stream: marks the change it answers.
  answer(m) {
    const li = this.pending.get(m.id);
    if (m.type === "error" && !li) {
      this.app.banner(`Server: ${m.code}: ${m.message}`, "info");
      return;
    }
    if (!li) return;
    this.pending.delete(m.id);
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

  togglePause() {
    this.send({ op: this.telar.status === "paused" ? "resume" : "pause" });
  }

  applyWind() {
    const a = (Number($("wind-dir").value) * Math.PI) / 180;
    const s = Number($("wind-speed").value);
    const c = { op: "wind", velocity: [s * Math.cos(a), 0, s * Math.sin(a)], viscosity: Number($("wind-visc").value) };
    if (!$("gusts").disabled) c.gusts = $("gusts").checked;
    this.send(c);
  }

  // ------------------------------------------------------------ mouse, keys

  setupMouse() {
    const { view, telar } = this;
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
          this.send({ op: "drag", ...ij(dragged), target }, { log: false });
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
          this.send({ op: "drag", ...ij(dragged), target });
        }
        this.send({ op: "release", ...ij(dragged) });
        dragged = -1;
      } else if (mode === "orbit" && !moved && view.n) {
        const k = view.pick(p[0], p[1]);
        telar.lastClickPick = k;
        if (k >= 0) this.send({ op: telar.pinned.includes(k) ? "unpin" : "pin", ...ij(k) });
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

  setupKeys() {
    document.addEventListener("keydown", (ev) => {
      const t = ev.target;
      if (t && (t.tagName === "INPUT" || t.tagName === "TEXTAREA" || t.tagName === "SELECT")) return;
      if (ev.ctrlKey || ev.metaKey || ev.altKey) return;
      if (ev.key === " ") {
        ev.preventDefault();
        this.togglePause();
      } else if (ev.key === "r") this.send({ op: "reset" });
      else if (ev.key === "v") this.view.resetView();
      else if (ev.key === "p") $("show-particles").click();
      else if (ev.key === "s") $("show-springs").click();
    });
  }
}

function windLabels() {
  $("wind-dir-out").textContent = `${Math.round($("wind-dir").value)}°`;
  $("wind-speed-out").textContent = `${$("wind-speed").value} m/s`;
}
