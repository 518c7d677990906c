// WebGL2 view of the cloth: a shaded two-sided mesh coloured by strain
// energy, optional overlays of particles and structural springs, pinned
// particles marked; an orbit camera; picking and unprojection for the mouse.

import { fitCanvas } from "./canvas.js";

const MESH_VS = `#version 300 es
layout(location = 0) in vec3 aPos;
layout(location = 1) in vec3 aNormal;
layout(location = 2) in float aStrain;
uniform mat4 uMVP;
uniform vec2 uRange;
out vec3 vNormal;
out vec3 vPos;
out float vT;
void main() {
  gl_Position = uMVP * vec4(aPos, 1.0);
  vNormal = aNormal;
  vPos = aPos;
  vT = clamp((aStrain - uRange.x) / max(uRange.y - uRange.x, 1e-30), 0.0, 1.0);
}`;

const MESH_FS = `#version 300 es
precision highp float;
in vec3 vNormal;
in vec3 vPos;
in float vT;
uniform vec3 uEye;
out vec4 outColor;
// Cold to warm (Moreland's cool-warm): blue, light grey, red.
vec3 cmap(float t) {
  vec3 c0 = vec3(0.230, 0.299, 0.754);
  vec3 c1 = vec3(0.865, 0.865, 0.865);
  vec3 c2 = vec3(0.706, 0.016, 0.150);
  return t < 0.5 ? mix(c0, c1, t * 2.0) : mix(c1, c2, t * 2.0 - 1.0);
}
void main() {
  vec3 n = normalize(vNormal);
  vec3 v = normalize(uEye - vPos);
  if (dot(n, v) < 0.0) n = -n; // two-sided: light the side we see
  vec3 l = normalize(vec3(0.4, 0.8, 0.6));
  float diff = abs(dot(n, l));
  float head = max(dot(n, v), 0.0);
  float spec = pow(max(dot(n, normalize(l + v)), 0.0), 32.0);
  vec3 base = cmap(vT);
  outColor = vec4(base * (0.25 + 0.45 * diff + 0.3 * head) + vec3(0.12) * spec, 1.0);
}`;

const OVERLAY_VS = `#version 300 es
layout(location = 0) in vec3 aPos;
layout(location = 1) in float aPinned;
uniform mat4 uMVP;
uniform float uSize;
out float vPin;
void main() {
  vPin = aPinned;
  gl_Position = uMVP * vec4(aPos, 1.0);
  gl_PointSize = aPinned > 0.5 ? uSize * 2.2 : uSize;
}`;

const OVERLAY_FS = `#version 300 es
precision highp float;
precision highp int;
in float vPin;
uniform int uMode; // 0: points, 2: lines
uniform vec4 uColor;
uniform vec4 uPinColor;
out vec4 outColor;
void main() {
  if (uMode != 2) {
    vec2 p = gl_PointCoord * 2.0 - 1.0;
    float r = dot(p, p);
    if (r > 1.0) discard;
    outColor = vPin > 0.5 ? (r > 0.55 ? vec4(0.0, 0.0, 0.0, 1.0) : uPinColor) : uColor;
  } else {
    outColor = uColor;
  }
}`;

function compile(gl, vs, fs) {
  const prog = gl.createProgram();
  for (const [type, src] of [[gl.VERTEX_SHADER, vs], [gl.FRAGMENT_SHADER, fs]]) {
    const s = gl.createShader(type);
    gl.shaderSource(s, src);
    gl.compileShader(s);
    if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) {
      throw new Error("shader: " + gl.getShaderInfoLog(s));
    }
    gl.attachShader(prog, s);
  }
  gl.linkProgram(prog);
  if (!gl.getProgramParameter(prog, gl.LINK_STATUS)) {
    throw new Error("shader link: " + gl.getProgramInfoLog(prog));
  }
  const u = {};
  const count = gl.getProgramParameter(prog, gl.ACTIVE_UNIFORMS);
  for (let k = 0; k < count; k++) {
    const name = gl.getActiveUniform(prog, k).name;
    u[name] = gl.getUniformLocation(prog, name);
  }
  return { prog, u };
}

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

// Whether WebGL is drawn in software (SwiftShader, llvmpipe): there,
// multisampling costs several times the frame, so it is left off.
function softwareWebGL() {
  const gl = document.createElement("canvas").getContext("webgl2");
  if (!gl) return false;
  const info = gl.getExtension("WEBGL_debug_renderer_info");
  const name = info ? gl.getParameter(info.UNMASKED_RENDERER_WEBGL) : gl.getParameter(gl.RENDERER);
  gl.getExtension("WEBGL_lose_context")?.loseContext();
  return /swiftshader|llvmpipe|software/i.test(String(name));
}

export class ClothView {
  constructor(canvas) {
    this.canvas = canvas;
    // Opaque (alpha: false): the page compositor copies the canvas instead
    // of blending it.
    const gl = canvas.getContext("webgl2", { antialias: !softwareWebGL(), alpha: false });
    if (!gl) throw new Error("this browser has no WebGL2; the viewer needs it");
    this.gl = gl;
    this.mesh = compile(gl, MESH_VS, MESH_FS);
    this.overlay = compile(gl, OVERLAY_VS, OVERLAY_FS);
    this.showParticles = false;
    this.showSprings = false;
    this.range = [0, 0];
    this.n = 0;
    this.cam = { target: [0, 0, 0], dist: 3, yaw: 0.35, pitch: 0.2 };
    this.home = { ...this.cam };
    this.dirty = true;
    this.vp = null;
    this.eye = [0, 0, 3];
  }

  // A new cloth (from `hello`): buffers sized for it.
  setup(nx, ny, triangles, pinned, orientation, spacing) {
    const gl = this.gl;
    const n = nx * ny;
    this.nx = nx;
    this.ny = ny;
    this.n = n;
    this.orientation = orientation;
    this.spacing = spacing;
    this.tri = new Uint32Array(triangles);
    this.positions = new Float32Array(3 * n);
    this.normals = new Float32Array(3 * n);
    this.strain = new Float32Array(n);
    this.pinnedFlags = new Float32Array(n);
    this.setPinned(pinned);
    const lines = [];
    for (let j = 0; j < ny; j++) {
      for (let i = 0; i < nx; i++) {
        const k = j * nx + i;
        if (i + 1 < nx) lines.push(k, k + 1);
        if (j + 1 < ny) lines.push(k, k + nx);
      }
    }
    this.lineCount = lines.length;
    const buf = (target, data, usage) => {
      const b = gl.createBuffer();
      gl.bindBuffer(target, b);
      gl.bufferData(target, data, usage);
      return b;
    };
    for (const b of this.buffers || []) gl.deleteBuffer(b);
    this.posBuf = buf(gl.ARRAY_BUFFER, this.positions, gl.DYNAMIC_DRAW);
    this.normBuf = buf(gl.ARRAY_BUFFER, this.normals, gl.DYNAMIC_DRAW);
    this.strainBuf = buf(gl.ARRAY_BUFFER, this.strain, gl.DYNAMIC_DRAW);
    this.pinBuf = buf(gl.ARRAY_BUFFER, this.pinnedFlags, gl.DYNAMIC_DRAW);
    const attr = (loc, b, size) => {
      gl.bindBuffer(gl.ARRAY_BUFFER, b);
      gl.enableVertexAttribArray(loc);
      gl.vertexAttribPointer(loc, size, gl.FLOAT, false, 0, 0);
    };
    this.meshVao = gl.createVertexArray();
    gl.bindVertexArray(this.meshVao);
    attr(0, this.posBuf, 3);
    attr(1, this.normBuf, 3);
    attr(2, this.strainBuf, 1);
    this.triBuf = buf(gl.ELEMENT_ARRAY_BUFFER, this.tri, gl.STATIC_DRAW);
    this.pointVao = gl.createVertexArray();
    gl.bindVertexArray(this.pointVao);
    attr(0, this.posBuf, 3);
    attr(1, this.pinBuf, 1);
    // The pinned particles' markers: an index list of just those, so a
    // frame draws a handful of points rather than all n.
    this.pinVao = gl.createVertexArray();
    gl.bindVertexArray(this.pinVao);
    attr(0, this.posBuf, 3);
    attr(1, this.pinBuf, 1);
    this.pinIdxBuf = buf(gl.ELEMENT_ARRAY_BUFFER, this.pinIdx, gl.DYNAMIC_DRAW);
    this.lineVao = gl.createVertexArray();
    gl.bindVertexArray(this.lineVao);
    attr(0, this.posBuf, 3);
    attr(1, this.pinBuf, 1);
    gl.vertexAttrib1f(1, 0);
    this.lineBuf = buf(gl.ELEMENT_ARRAY_BUFFER, new Uint32Array(lines), gl.STATIC_DRAW);
    gl.bindVertexArray(null);
    this.buffers = [this.posBuf, this.normBuf, this.strainBuf, this.pinBuf, this.pinIdxBuf, this.triBuf, this.lineBuf];
    this.fitted = false;
    this.hiSmooth = 0;
  }

  setPinned(list) {
    const gl = this.gl;
    this.pinnedList = list.slice();
    this.pinnedFlags.fill(0);
    for (const k of list) if (k < this.n) this.pinnedFlags[k] = 1;
    this.pinIdx = new Uint32Array(list.filter((k) => k < this.n));
    if (this.pinBuf) {
      gl.bindBuffer(gl.ARRAY_BUFFER, this.pinBuf);
      gl.bufferData(gl.ARRAY_BUFFER, this.pinnedFlags, gl.DYNAMIC_DRAW);
      gl.bindVertexArray(this.pinVao);
      gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, this.pinIdx, gl.DYNAMIC_DRAW);
      gl.bindVertexArray(null);
    }
    this.dirty = true;
  }

  // A frame's arrays (views into the binary message, or null).
  update(pos, strain) {
    if (pos) this.positions.set(pos);
    if (strain) {
      this.strain.set(strain);
      let hi = 0;
      for (let k = 0; k < strain.length; k++) if (strain[k] > hi) hi = strain[k];
      this.hiSmooth = hi > this.hiSmooth ? hi : this.hiSmooth + (hi - this.hiSmooth) * 0.05;
      this.range = [0, this.hiSmooth];
    }
    if (pos) {
      this.computeNormals();
      if (!this.fitted) {
        this.fit();
        this.fitted = true;
      }
    }
    this.uploaded = false;
    this.dirty = true;
  }

  computeNormals() {
    const p = this.positions;
    const nrm = this.normals;
    const t = this.tri;
    nrm.fill(0);
    for (let k = 0; k < t.length; k += 3) {
      const a = 3 * t[k];
      const b = 3 * t[k + 1];
      const c = 3 * t[k + 2];
      const ux = p[b] - p[a], uy = p[b + 1] - p[a + 1], uz = p[b + 2] - p[a + 2];
      const vx = p[c] - p[a], vy = p[c + 1] - p[a + 1], vz = p[c + 2] - p[a + 2];
      const nx = uy * vz - uz * vy, ny = uz * vx - ux * vz, nz = ux * vy - uy * vx;
      for (const q of [a, b, c]) {
        nrm[q] += nx;
        nrm[q + 1] += ny;
        nrm[q + 2] += nz;
      }
    }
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
    const s = (this.cam.dist * 2 * Math.tan(FOVY / 2)) / this.canvas.clientHeight;
    this.cam.target = add(this.cam.target, add(scale(r, -dx * s), scale(u, dy * s)));
    this.dirty = true;
  }

  zoom(deltaY) {
    this.cam.dist *= Math.exp(deltaY * 0.001);
    this.dirty = true;
  }

  resize() {
    if (fitCanvas(this.canvas)) this.dirty = true;
  }

  matrices() {
    const { eye } = this.basis();
    const aspect = this.canvas.clientWidth / Math.max(1, this.canvas.clientHeight);
    const near = Math.max(this.cam.dist * 0.01, 1e-4);
    const proj = perspective(FOVY, aspect, near, this.cam.dist * 100);
    const view = lookAt(eye, this.cam.target, [0, 1, 0]);
    this.eye = eye;
    this.vp = mul(proj, view);
    return this.vp;
  }

  draw() {
    const gl = this.gl;
    this.resize();
    gl.viewport(0, 0, this.canvas.width, this.canvas.height);
    gl.clearColor(0.11, 0.12, 0.14, 1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    this.dirty = false;
    if (!this.n) return;
    const vp = this.matrices();
    if (!this.uploaded) {
      gl.bindBuffer(gl.ARRAY_BUFFER, this.posBuf);
      gl.bufferSubData(gl.ARRAY_BUFFER, 0, this.positions);
      gl.bindBuffer(gl.ARRAY_BUFFER, this.normBuf);
      gl.bufferSubData(gl.ARRAY_BUFFER, 0, this.normals);
      gl.bindBuffer(gl.ARRAY_BUFFER, this.strainBuf);
      gl.bufferSubData(gl.ARRAY_BUFFER, 0, this.strain);
      this.uploaded = true;
    }
    gl.enable(gl.DEPTH_TEST);
    gl.disable(gl.CULL_FACE);
    gl.enable(gl.POLYGON_OFFSET_FILL);
    gl.polygonOffset(1, 1);
    gl.useProgram(this.mesh.prog);
    gl.uniformMatrix4fv(this.mesh.u.uMVP, false, vp);
    gl.uniform2f(this.mesh.u.uRange, this.range[0], this.range[1]);
    gl.uniform3f(this.mesh.u.uEye, ...this.eye);
    gl.bindVertexArray(this.meshVao);
    gl.drawElements(gl.TRIANGLES, this.tri.length, gl.UNSIGNED_INT, 0);
    gl.disable(gl.POLYGON_OFFSET_FILL);

    const o = this.overlay;
    gl.useProgram(o.prog);
    gl.uniformMatrix4fv(o.u.uMVP, false, vp);
    gl.uniform4f(o.u.uPinColor, 1.0, 0.8, 0.1, 1.0);
    if (this.showSprings) {
      gl.uniform1i(o.u.uMode, 2);
      gl.uniform4f(o.u.uColor, 0.1, 0.1, 0.1, 1.0);
      gl.bindVertexArray(this.lineVao);
      gl.drawElements(gl.LINES, this.lineCount, gl.UNSIGNED_INT, 0);
    }
    const size = Math.max(2, Math.min(8, (0.25 * this.canvas.height) / Math.max(this.nx, this.ny)));
    gl.uniform1f(o.u.uSize, size);
    gl.bindVertexArray(this.pointVao);
    if (this.showParticles) {
      gl.uniform1i(o.u.uMode, 0);
      gl.uniform4f(o.u.uColor, 0.95, 0.95, 0.95, 1.0);
      gl.drawArrays(gl.POINTS, 0, this.n);
    }
    // Pins on top of everything.
    gl.disable(gl.DEPTH_TEST);
    if (this.pinIdx.length) {
      gl.uniform1i(o.u.uMode, 0);
      gl.bindVertexArray(this.pinVao);
      gl.drawElements(gl.POINTS, this.pinIdx.length, gl.UNSIGNED_INT, 0);
    }
    gl.bindVertexArray(null);
    // Hand the frame to the rasteriser now rather than when the page is
    // composited: with software WebGL that wait is most of a frame.
    gl.flush();
  }

  // Particle k in CSS pixels from the canvas's top left, or null if behind.
  project(k) {
    const vp = this.vp || this.matrices();
    const p = this.positions;
    const x = p[3 * k], y = p[3 * k + 1], z = p[3 * k + 2];
    const cx = vp[0] * x + vp[4] * y + vp[8] * z + vp[12];
    const cy = vp[1] * x + vp[5] * y + vp[9] * z + vp[13];
    const cw = vp[3] * x + vp[7] * y + vp[11] * z + vp[15];
    if (cw <= 0) return null;
    return [((cx / cw + 1) / 2) * this.canvas.clientWidth, ((1 - cy / cw) / 2) * this.canvas.clientHeight];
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
    const w = this.canvas.clientWidth, h = this.canvas.clientHeight;
    const t = Math.tan(FOVY / 2);
    const nx = (px / w) * 2 - 1, ny = 1 - (py / h) * 2;
    const dir = norm(add(f, add(scale(r, nx * t * (w / h)), scale(u, ny * t))));
    const s = dot(sub(p, eye), f) / dot(dir, f);
    return add(eye, scale(dir, s));
  }
}

// The colour map on the CPU, for the colour bar (same stops as the shader).
export function coolWarm(t) {
  const c0 = [0.230, 0.299, 0.754], c1 = [0.865, 0.865, 0.865], c2 = [0.706, 0.016, 0.150];
  const [a, b, s] = t < 0.5 ? [c0, c1, t * 2] : [c1, c2, t * 2 - 1];
  return a.map((v, d) => Math.round(255 * (v + (b[d] - v) * s)));
}
