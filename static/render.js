// The 3D view of the cloth: a shaded two-sided mesh coloured by strain
// energy, optional overlays of particles and structural springs, pinned
// particles marked; an orbit camera; picking and unprojection for the mouse.
//
// The WebGL side is in gl.js; this class holds the camera, the latest
// positions (for picking) and the colour scale's range, and decides when a
// picture is due.

import { deviceSize } from "./canvas.js";
import { ClothGL, COOL_WARM } from "./gl.js";
import { FrameQueue } from "./frames.js";
import { obstacleMeshes } from "./obstacles.js";

// Column-major 4x4 matrices.
function perspective(fovy, aspect, near, far) {
  const f = 1 / Math.tan(fovy / 2);
  const nf = 1 / (near - far);
  return new Float32Array([f / aspect, 0, 0, 0, 0, f, 0, 0, 0, 0, (far + near) * nf, -1, 0, 0, 2 * far * near * nf, 0]);
}
const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
const add = (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
const scale = (a, s) => [a[0] * s, a[1] * s, a[2] * s];
const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
const norm = (a) => scale(a, 1 / (Math.hypot(a[0], a[1], a[2]) || 1));
function lookAt(eye, target, up) {
  const f = norm(sub(target, eye));
  const r = norm(cross(f, up));
  const u = cross(r, f);
  return new Float32Array([
    r[0], u[0], -f[0], 0, r[1], u[1], -f[1], 0, r[2], u[2], -f[2], 0,
    -dot(r, eye), -dot(u, eye), dot(f, eye), 1,
  ]);
}
function mul(a, b) {
  const o = new Float32Array(16);
  for (let c = 0; c < 4; c++) {
    for (let r = 0; r < 4; r++) {
      let s = 0;
      for (let k = 0; k < 4; k++) s += a[k * 4 + r] * b[c * 4 + k];
      o[c * 4 + r] = s;
    }
  }
  return o;
}

const FOVY = (45 * Math.PI) / 180;

// Run `f` in a task of its own once the current one (a display frame)
// ends: at "user-blocking" priority ahead of the page's other waiting tasks
// (network messages among them), at "user-visible" among them, where the
// browser has a prioritised task scheduler.
export function afterFrame(f, priority = "user-blocking") {
  if (globalThis.scheduler?.postTask) {
    scheduler.postTask(f, { priority });
  } else {
    setTimeout(f, 0);
  }
}

export class ClothView {
  // `element`: the view on the page, which takes the pointer and sets the
  // size; `canvas`: the WebGL canvas inside it, which covers the part of it
  // a picture draws (region.js, drawnRegion).
  constructor(element, canvas) {
    this.canvas = canvas;
    this.showParticles = false;
    this.showSprings = false;
    // Never the simplified mesh (gl.js, lod.js); how many pictures used it,
    // and how many triangles all pictures drew.
    this.fullDetail = false;
    // The canvas covers the whole view in every picture, not only what is
    // drawn (for comparisons).
    this.wholeCanvas = false;
    this.simplifiedDrawn = 0;
    this.trianglesDrawn = 0;
    this.range = [0, 0];
    this.n = 0;
    this.cam = { target: [0, 0, 0], dist: 3, yaw: 0.35, pitch: 0.2 };
    this.home = { ...this.cam };
    this.dirty = true;
    this.vp = null;
    this.eye = [0, 0, 3];
    // Called after each picture drawn.
    this.onDrawn = () => {};
    this.drawing = new ClothGL(canvas);
    this.queue = new FrameQueue();
    // The view's size on screen, in CSS pixels, as the browser last laid
    // it out: reading clientWidth in every frame would make the page lay
    // itself out then, whenever anything had changed.
    this.css = [element.clientWidth, element.clientHeight];
    if (typeof ResizeObserver === "function") {
      new ResizeObserver((entries) => {
        const r = entries[entries.length - 1].contentRect;
        this.css = [r.width, r.height];
        this.dirty = true;
      }).observe(element);
    }
  }

  // The view's size in device pixels (the drawing buffer's scale).
  bufferSize() {
    return deviceSize(this.css[0], this.css[1]);
  }

  // A new cloth (from `hello`), with the spec's obstacles (may be absent).
  // `extent` (m): the cloth's largest side at rest.
  setup(nx, ny, triangles, pinned, orientation, spacing, obstacles, extent) {
    const n = nx * ny;
    this.nx = nx;
    this.ny = ny;
    this.n = n;
    this.orientation = orientation;
    this.spacing = spacing;
    this.positions = new Float32Array(3 * n);
    this.strain = new Float32Array(n);
    this.drawing.setup(nx, ny, triangles);
    this.drawing.setObstacles(obstacleMeshes(obstacles, extent ?? spacing * Math.max(nx, ny)));
    this.time = 0;
    this.setPinned(pinned);
    this.fitted = false;
    this.hiSmooth = 0;
    this.queue.clear();
    this.dirty = true;
  }

  setPinned(list) {
    this.drawing.setPinned(list);
    this.dirty = true;
  }

  // The cloth tore (or was mended): the triangles left, flat.
  setTriangles(triangles) {
    this.drawing.setTriangles(triangles);
    this.dirty = true;
  }

  // A frame as it arrives (views into the binary message, or null for a
  // field it lacks; its simulated time, s): kept here for picking and
  // queued for drawing.
  update(pos, strain, time) {
    if (pos) this.positions.set(pos);
    if (strain) {
      this.strain.set(strain);
      let hi = 0;
      for (let k = 0; k < strain.length; k++) if (strain[k] > hi) hi = strain[k];
      this.hiSmooth = hi > this.hiSmooth ? hi : this.hiSmooth + (hi - this.hiSmooth) * 0.05;
      if (this.hiSmooth !== this.range[1]) {
        this.range = [0, this.hiSmooth];
        this.dirty = true;
      }
    }
    if (pos && !this.fitted) {
      this.fit();
      this.fitted = true;
    }
    // Views into the message's own buffer, which nothing reuses: no copy.
    this.queue.push([pos, strain, time]);
  }

  // Frame the cloth: its bounding box, grown downwards for a horizontal
  // cloth that will hang.
  fit() {
    const p = this.positions;
    const lo = [Infinity, Infinity, Infinity];
    const hi = [-Infinity, -Infinity, -Infinity];
    for (let k = 0; k < p.length; k += 3) {
      for (let d = 0; d < 3; d++) {
        lo[d] = Math.min(lo[d], p[k + d]);
        hi[d] = Math.max(hi[d], p[k + d]);
      }
    }
    if (!Number.isFinite(lo[0])) return;
    if (this.orientation === "horizontal") {
      lo[1] -= 0.8 * Math.max(hi[0] - lo[0], hi[2] - lo[2]);
    } else {
      lo[1] -= 0.3 * (hi[0] - lo[0]);
    }
    const c = scale(add(lo, hi), 0.5);
    const r = Math.max(0.5 * Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]), 1e-3);
    const horiz = this.orientation === "horizontal";
    this.home = { target: c, dist: (r / Math.sin(FOVY / 2)) * 1.05, yaw: horiz ? 0.6 : 0.3, pitch: horiz ? 0.35 : 0.15 };
    this.resetView();
  }

  resetView() {
    this.cam = { ...this.home, target: this.home.target.slice() };
    this.dirty = true;
  }

  basis() {
    const { target, dist, yaw, pitch } = this.cam;
    const off = [Math.cos(pitch) * Math.sin(yaw), Math.sin(pitch), Math.cos(pitch) * Math.cos(yaw)];
    const eye = add(target, scale(off, dist));
    const f = norm(sub(target, eye));
    const r = norm(cross(f, [0, 1, 0]));
    const u = cross(r, f);
    return { eye, f, r, u };
  }

  orbit(dx, dy) {
    this.cam.yaw -= dx * 0.008;
    this.cam.pitch = Math.max(-1.55, Math.min(1.55, this.cam.pitch + dy * 0.008));
    this.dirty = true;
  }

  pan(dx, dy) {
    const { r, u } = this.basis();
    const s = (this.cam.dist * 2 * Math.tan(FOVY / 2)) / Math.max(1, this.css[1]);
    this.cam.target = add(this.cam.target, add(scale(r, -dx * s), scale(u, dy * s)));
    this.dirty = true;
  }

  zoom(deltaY) {
    this.cam.dist *= Math.exp(deltaY * 0.001);
    this.dirty = true;
  }

  matrices() {
    const { eye } = this.basis();
    const aspect = this.css[0] / Math.max(1, this.css[1]);
    const near = Math.max(this.cam.dist * 0.01, 1e-4);
    const proj = perspective(FOVY, aspect, near, this.cam.dist * 100);
    const view = lookAt(eye, this.cam.target, [0, 1, 0]);
    this.eye = eye;
    this.vp = mul(proj, view);
    return this.vp;
  }

  // Once per display frame (from requestAnimationFrame): if a frame is
  // waiting or anything changed, a picture is due, and it is drawn in a task
  // of its own straight after this display frame.
  //
  // Why not here: the page shows the canvas as it is at the end of the
  // animation frame, and in software compositing it reads the canvas back
  // then, waiting until the picture is finished. Drawn here, a picture's
  // whole rasterisation falls inside that wait, on the main thread's
  // critical path. Drawn just after, it rasterises while the page waits for
  // the next display frame, and that frame's read finds it ready. The
  // picture is one display frame later; each one drawn is still shown once.
  tick() {
    if (this.pending) return;
    const [width, height] = this.bufferSize();
    if (!this.drawnSize || this.drawnSize[0] !== width || this.drawnSize[1] !== height) this.dirty = true;
    if (!this.dirty && !this.queue.size) return;
    this.pending = true;
    afterFrame(() => this.drawNow());
  }

  // The picture tick() asked for: the oldest waiting frame, then a draw.
  drawNow() {
    this.pending = false;
    const frame = this.queue.next();
    if (frame) {
      this.drawing.update(frame[0], frame[1]);
      if (Number.isFinite(frame[2])) this.time = frame[2];
    }
    const [width, height] = this.bufferSize();
    this.dirty = false;
    this.drawnSize = [width, height];
    const state = {
      width,
      height,
      vp: this.n ? this.matrices() : null,
      eye: this.eye,
      pixels: (0.5 * height) / Math.tan(FOVY / 2),
      range: this.range,
      showParticles: this.showParticles,
      showSprings: this.showSprings,
      fullDetail: this.fullDetail,
      whole: this.wholeCanvas,
      time: this.time,
    };
    this.drawing.draw(state);
    if (this.drawing.simplified) this.simplifiedDrawn++;
    this.trianglesDrawn += this.drawing.trianglesDrawn || 0;
    this.onDrawn();
  }

  // Particle k in CSS pixels from the view's top left, or null if behind.
  project(k) {
    const vp = this.vp || this.matrices();
    const p = this.positions;
    const x = p[3 * k], y = p[3 * k + 1], z = p[3 * k + 2];
    const cx = vp[0] * x + vp[4] * y + vp[8] * z + vp[12];
    const cy = vp[1] * x + vp[5] * y + vp[9] * z + vp[13];
    const cw = vp[3] * x + vp[7] * y + vp[11] * z + vp[15];
    if (cw <= 0) return null;
    return [((cx / cw + 1) / 2) * this.css[0], ((1 - cy / cw) / 2) * this.css[1]];
  }

  // The particle nearest (px, py) on screen, within `radius` CSS pixels.
  pick(px, py, radius = 14) {
    let best = -1;
    let bestD = radius * radius;
    for (let k = 0; k < this.n; k++) {
      const s = this.project(k);
      if (!s) continue;
      const d = (s[0] - px) ** 2 + (s[1] - py) ** 2;
      if (d < bestD) {
        bestD = d;
        best = k;
      }
    }
    return best;
  }

  // The point under (px, py) on the plane through `p` facing the camera.
  unproject(px, py, p) {
    const { eye, f, r, u } = this.basis();
    const [w, h] = this.css;
    const t = Math.tan(FOVY / 2);
    const nx = (px / w) * 2 - 1, ny = 1 - (py / h) * 2;
    const dir = norm(add(f, add(scale(r, nx * t * (w / h)), scale(u, ny * t))));
    const s = dot(sub(p, eye), f) / dot(dir, f);
    return add(eye, scale(dir, s));
  }
}

// The colour map on the CPU, for the colour bar (the shaders' stops).
export function coolWarm(t) {
  const [c0, c1, c2] = COOL_WARM;
  const [a, b, s] = t < 0.5 ? [c0, c1, t * 2] : [c1, c2, t * 2 - 1];
  return a.map((v, d) => Math.round(255 * (v + (b[d] - v) * s)));
}
