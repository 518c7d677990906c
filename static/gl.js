// The cloth's WebGL2 drawing, apart from everything else: buffers, shaders
// and one draw call per layer. It knows nothing of the camera or the page:
// each draw gets its matrices and sizes.

import { AdaptiveMesh } from "./lod.js";
import { drawnRegion, flipY, regionView } from "./region.js";

// The light and the colour map, shared by the shaders and the CPU's
// per-vertex lighting below (and the colour bar, through render.js).
// Cold to warm (Moreland's cool-warm): blue, light grey, red.
export const COOL_WARM = [
  [0.230, 0.299, 0.754],
  [0.865, 0.865, 0.865],
  [0.706, 0.016, 0.150],
];
const LIGHT = (() => {
  const l = [0.4, 0.8, 0.6];
  const r = Math.sqrt(l[0] * l[0] + l[1] * l[1] + l[2] * l[2]);
  return l.map((x) => x / r);
})();
// colour = base * (AMBIENT + DIFFUSE |n.l| + HEADLIGHT max(n.v, 0))
//        + SPECULAR max(n.h, 0)^32, with h the half vector of l and v.
const AMBIENT = 0.25;
const DIFFUSE = 0.45;
const HEADLIGHT = 0.3;
const SPECULAR = 0.12;
const vec3 = (c) => `vec3(${c.map((x) => x.toFixed(6)).join(", ")})`;

// From this many triangles on, the cloth is lit per particle, on the CPU,
// rather than per pixel, and may be drawn simplified (lod.js). Per
// particle and per pixel lighting look alike once triangles are a few
// pixels across, which is what dense meshes have at any ordinary zoom; and
// in software WebGL the per-pixel shader takes about a third of a 64 x 64
// cloth's drawing time (docs/viewer.md, "Drawing rate").
export const DENSE_TRIANGLES = 2048;

// The simplified mesh puts every particle within this many pixels of where
// the full mesh has it, and its colour within COLOR_TOLERANCE levels (of
// 255, in each of red, green and blue) of the particle's own.
export const LOD_TOLERANCE = 0.5;
export const COLOR_TOLERANCE = 2;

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
vec3 cmap(float t) {
  vec3 c0 = ${vec3(COOL_WARM[0])};
  vec3 c1 = ${vec3(COOL_WARM[1])};
  vec3 c2 = ${vec3(COOL_WARM[2])};
  return t < 0.5 ? mix(c0, c1, t * 2.0) : mix(c1, c2, t * 2.0 - 1.0);
}
void main() {
  vec3 n = normalize(vNormal);
  vec3 v = normalize(uEye - vPos);
  if (dot(n, v) < 0.0) n = -n; // two-sided: light the side we see
  vec3 l = ${vec3(LIGHT)};
  float diff = abs(dot(n, l));
  float head = max(dot(n, v), 0.0);
  float spec = pow(max(dot(n, normalize(l + v)), 0.0), 32.0);
  vec3 base = cmap(vT);
  outColor = vec4(base * (${AMBIENT.toFixed(3)} + ${DIFFUSE.toFixed(3)} * diff + ${HEADLIGHT.toFixed(3)} * head) + vec3(${SPECULAR.toFixed(3)}) * spec, 1.0);
}`;

// A dense mesh: each particle's colour, lit on the CPU (ClothGL.shade), as
// a vertex colour, interpolated across the triangles (the full mesh's or
// the simplified one's).
const LIT_VS = `#version 300 es
layout(location = 0) in vec3 aPos;
layout(location = 1) in vec4 aColor;
uniform mat4 uMVP;
out vec4 vColor;
void main() {
  gl_Position = uMVP * vec4(aPos, 1.0);
  vColor = aColor;
}`;

const LIT_FS = `#version 300 es
precision mediump float;
in vec4 vColor;
out vec4 outColor;
void main() {
  outColor = vColor;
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

// Obstacles: a flat slate colour, lit from the same light as the cloth,
// shifted by uOffset (a moving obstacle's velocity times the time).
const SOLID_VS = `#version 300 es
layout(location = 0) in vec3 aPos;
layout(location = 1) in vec3 aNormal;
uniform mat4 uMVP;
uniform vec3 uOffset;
out vec3 vNormal;
out vec3 vPos;
void main() {
  vPos = aPos + uOffset;
  vNormal = aNormal;
  gl_Position = uMVP * vec4(vPos, 1.0);
}`;

const SOLID_FS = `#version 300 es
precision highp float;
in vec3 vNormal;
in vec3 vPos;
uniform vec3 uEye;
uniform vec3 uColor;
out vec4 outColor;
void main() {
  vec3 n = normalize(vNormal);
  vec3 v = normalize(uEye - vPos);
  if (dot(n, v) < 0.0) n = -n;
  vec3 l = ${vec3(LIGHT)};
  float diff = max(dot(n, l), 0.0);
  outColor = vec4(uColor * (0.3 + 0.55 * diff + 0.15 * max(dot(n, v), 0.0)), 1.0);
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

// Whether WebGL is drawn in software (SwiftShader, llvmpipe): there,
// multisampling costs several times the frame, so it is left off.
function softwareWebGL() {
  const probe = document.createElement("canvas");
  const gl = probe.getContext("webgl2");
  if (!gl) return false;
  const info = gl.getExtension("WEBGL_debug_renderer_info");
  const name = info ? gl.getParameter(info.UNMASKED_RENDERER_WEBGL) : gl.getParameter(gl.RENDERER);
  gl.getExtension("WEBGL_lose_context")?.loseContext();
  return /swiftshader|llvmpipe|software/i.test(String(name));
}

// Calls f(lo, hi) for each edge of each triangle, in the list's order.
function eachEdge(tri, f) {
  for (let t = 0; t < tri.length; t += 3) {
    for (let e = 0; e < 3; e++) {
      const a = tri[t + e];
      const b = tri[t + ((e + 1) % 3)];
      f(Math.min(a, b), Math.max(a, b));
    }
  }
}

// Every edge of a triangle list, once (a triangle mesh's springs along
// its triangles).
export function edgeLines(tri) {
  const seen = new Set();
  const out = [];
  eachEdge(tri, (lo, hi) => {
    const key = lo * 4294967296 + hi;
    if (!seen.has(key)) {
      seen.add(key);
      out.push(lo, hi);
    }
  });
  return new Uint32Array(out);
}

// The grid lines (edges along i or j, not the diagonals) of a triangle list
// on rows of nx particles, each once.
export function gridLines(tri, nx) {
  const seen = new Set();
  const out = [];
  eachEdge(tri, (lo, hi) => {
    const d = hi - lo;
    const along = (d === 1 && hi % nx !== 0) || d === nx;
    if (along && !seen.has(lo * 4 + (d === 1 ? 0 : 1))) {
      seen.add(lo * 4 + (d === 1 ? 0 : 1));
      out.push(lo, hi);
    }
  });
  return new Uint32Array(out);
}

export class ClothGL {
  constructor(canvas) {
    this.canvas = canvas;
    // The part of the view the canvas covers (drawnRegion), and where the
    // canvas was last placed.
    this.region = null;
    this.placed = "";
    // Opaque (alpha: false): the page compositor copies the canvas instead
    // of blending it.
    const gl = canvas.getContext("webgl2", { antialias: !softwareWebGL(), alpha: false });
    if (!gl) throw new Error("this browser has no WebGL2; the viewer needs it");
    this.gl = gl;
    this.mesh = compile(gl, MESH_VS, MESH_FS);
    this.lit = compile(gl, LIT_VS, LIT_FS);
    this.overlay = compile(gl, OVERLAY_VS, OVERLAY_FS);
    this.solid = compile(gl, SOLID_VS, SOLID_FS);
    this.solids = [];
    this.n = 0;
    this.pinIdx = new Uint32Array(0);
  }

  // A new cloth: buffers sized for nx * ny particles and its triangles.
  setup(nx, ny, triangles) {
    const gl = this.gl;
    const n = nx * ny;
    this.nx = nx;
    this.ny = ny;
    this.n = n;
    // 16-bit indices where they reach every particle: less to fetch.
    const Index = n <= 65536 ? Uint16Array : Uint32Array;
    this.indexType = n <= 65536 ? gl.UNSIGNED_SHORT : gl.UNSIGNED_INT;
    this.Index = Index;
    this.tri = new Index(triangles);
    // A triangle mesh comes as one row of vertices with triangles.
    this.surface = ny === 1 && triangles.length > 0;
    this.side = this.surface ? Math.sqrt(n) : Math.max(nx, ny);
    this.fullTriangles = this.surface ? 0 : 2 * Math.max(0, nx - 1) * Math.max(0, ny - 1);
    // Only dense cloths are simplified (draw()).
    this.lod = this.fullTriangles >= DENSE_TRIANGLES ? new AdaptiveMesh(nx, ny) : null;
    this.positions = new Float32Array(3 * n);
    this.normals = new Float32Array(3 * n);
    this.strain = new Float32Array(n);
    this.colors = new Uint8Array(4 * n);
    this.pinnedFlags = new Float32Array(n);
    const grid = [];
    for (let j = 0; j < ny; j++) {
      for (let i = 0; i < nx; i++) {
        const k = j * nx + i;
        if (i + 1 < nx) grid.push(k, k + 1);
        if (j + 1 < ny) grid.push(k, k + nx);
      }
    }
    const lines = this.surface ? edgeLines(this.tri) : new Uint32Array(grid);
    this.lineCount = lines.length;
    const buf = (target, data, usage) => {
      const b = gl.createBuffer();
      gl.bindBuffer(target, b);
      gl.bufferData(target, data, usage);
      return b;
    };
    for (const b of this.buffers || []) gl.deleteBuffer(b);
    for (const v of this.vaos || []) gl.deleteVertexArray(v);
    this.posBuf = buf(gl.ARRAY_BUFFER, this.positions, gl.DYNAMIC_DRAW);
    this.normBuf = buf(gl.ARRAY_BUFFER, this.normals, gl.DYNAMIC_DRAW);
    this.strainBuf = buf(gl.ARRAY_BUFFER, this.strain, gl.DYNAMIC_DRAW);
    this.colorBuf = buf(gl.ARRAY_BUFFER, this.colors, gl.DYNAMIC_DRAW);
    this.pinBuf = buf(gl.ARRAY_BUFFER, this.pinnedFlags, gl.DYNAMIC_DRAW);
    const attr = (loc, b, size, type = gl.FLOAT) => {
      gl.bindBuffer(gl.ARRAY_BUFFER, b);
      gl.enableVertexAttribArray(loc);
      gl.vertexAttribPointer(loc, size, type, type !== gl.FLOAT, 0, 0);
    };
    this.meshVao = gl.createVertexArray();
    gl.bindVertexArray(this.meshVao);
    attr(0, this.posBuf, 3);
    attr(1, this.normBuf, 3);
    attr(2, this.strainBuf, 1);
    this.triBuf = buf(gl.ELEMENT_ARRAY_BUFFER, this.tri, gl.STATIC_DRAW);
    // The same triangles lit per particle, and the simplified ones.
    this.litVao = gl.createVertexArray();
    gl.bindVertexArray(this.litVao);
    attr(0, this.posBuf, 3);
    attr(1, this.colorBuf, 4, gl.UNSIGNED_BYTE);
    gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, this.triBuf);
    this.lodVao = gl.createVertexArray();
    gl.bindVertexArray(this.lodVao);
    attr(0, this.posBuf, 3);
    attr(1, this.colorBuf, 4, gl.UNSIGNED_BYTE);
    this.lodBuf = buf(gl.ELEMENT_ARRAY_BUFFER, this.lod ? this.lod.indices : new Index(0), gl.DYNAMIC_DRAW);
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
    this.lineBuf = buf(gl.ELEMENT_ARRAY_BUFFER, lines, gl.STATIC_DRAW);
    gl.bindVertexArray(null);
    this.buffers = [this.posBuf, this.normBuf, this.strainBuf, this.colorBuf, this.pinBuf, this.pinIdxBuf, this.triBuf, this.lodBuf, this.lineBuf];
    this.vaos = [this.meshVao, this.litVao, this.lodVao, this.pointVao, this.pinVao, this.lineVao];
    this.setPinned([]);
  }

  // The obstacles' meshes (obstacles.js), replacing any before.
  setObstacles(meshes) {
    const gl = this.gl;
    for (const s of this.solids) {
      gl.deleteBuffer(s.posBuf);
      gl.deleteBuffer(s.normBuf);
      gl.deleteBuffer(s.idxBuf);
      gl.deleteVertexArray(s.vao);
    }
    this.solids = meshes.map((m) => {
      const vao = gl.createVertexArray();
      gl.bindVertexArray(vao);
      const attr = (loc, data) => {
        const b = gl.createBuffer();
        gl.bindBuffer(gl.ARRAY_BUFFER, b);
        gl.bufferData(gl.ARRAY_BUFFER, data, gl.STATIC_DRAW);
        gl.enableVertexAttribArray(loc);
        gl.vertexAttribPointer(loc, 3, gl.FLOAT, false, 0, 0);
        return b;
      };
      const posBuf = attr(0, m.positions);
      const normBuf = attr(1, m.normals);
      const idxBuf = gl.createBuffer();
      gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, idxBuf);
      gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, m.indices, gl.STATIC_DRAW);
      gl.bindVertexArray(null);
      return { vao, posBuf, normBuf, idxBuf, count: m.indices.length, velocity: m.velocity, plane: m.shape === "plane" };
    });
  }

  // The obstacles at simulated time `s.time`, s, seen through `vp`.
  drawSolids(s, vp) {
    const gl = this.gl;
    if (!this.solids.length) return;
    const p = this.solid;
    gl.useProgram(p.prog);
    gl.uniformMatrix4fv(p.u.uMVP, false, vp);
    gl.uniform3f(p.u.uEye, s.eye[0], s.eye[1], s.eye[2]);
    const t = s.time || 0;
    for (const o of this.solids) {
      const v = o.velocity;
      gl.uniform3f(p.u.uOffset, v[0] * t, v[1] * t, v[2] * t);
      if (o.plane) gl.uniform3f(p.u.uColor, 0.42, 0.45, 0.4);
      else gl.uniform3f(p.u.uColor, 0.55, 0.6, 0.7);
      gl.bindVertexArray(o.vao);
      gl.drawElements(gl.TRIANGLES, o.count, gl.UNSIGNED_INT, 0);
    }
    gl.bindVertexArray(null);
  }

  // The cloth tore: draw only the triangles left (and the grid lines along
  // their edges); normals follow, as they are summed over this.tri.
  setTriangles(triangles) {
    const gl = this.gl;
    this.tri = new this.Index(triangles);
    gl.bindVertexArray(this.meshVao);
    gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, this.triBuf);
    gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, this.tri, gl.STATIC_DRAW);
    const lines = this.surface ? edgeLines(this.tri) : gridLines(this.tri, this.nx);
    this.lineCount = lines.length;
    gl.bindVertexArray(this.lineVao);
    gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, this.lineBuf);
    gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, lines, gl.STATIC_DRAW);
    gl.bindVertexArray(null);
    this.computeNormals();
    this.uploaded = false;
  }

  setPinned(list) {
    const gl = this.gl;
    this.pinnedFlags.fill(0);
    for (const k of list) if (k < this.n) this.pinnedFlags[k] = 1;
    this.pinIdx = new Uint32Array(list.filter((k) => k < this.n));
    gl.bindBuffer(gl.ARRAY_BUFFER, this.pinBuf);
    gl.bufferData(gl.ARRAY_BUFFER, this.pinnedFlags, gl.DYNAMIC_DRAW);
    gl.bindVertexArray(this.pinVao);
    gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, this.pinIdx, gl.DYNAMIC_DRAW);
    gl.bindVertexArray(null);
  }

  // A frame's arrays (either may be null: unchanged).
  update(pos, strain) {
    if (pos) {
      this.positions.set(pos);
      this.computeNormals();
    }
    if (strain) this.strain.set(strain);
    this.uploaded = false;
  }

  // The dense path's colours: the mesh shader's lighting (MESH_FS), at each
  // particle, into this.colors (RGBA, 8 bits each).
  shade(eye, range) {
    const p = this.positions;
    const nrm = this.normals;
    const strain = this.strain;
    const out = this.colors;
    const [lx, ly, lz] = LIGHT;
    const [c0, c1, c2] = COOL_WARM;
    const lo = range[0];
    const span = Math.max(range[1] - range[0], 1e-30);
    for (let k = 0, a = 0, q = 0; k < this.n; k++, a += 3, q += 4) {
      let nx = nrm[a], ny = nrm[a + 1], nz = nrm[a + 2];
      const nl = Math.sqrt(nx * nx + ny * ny + nz * nz) || 1;
      nx /= nl;
      ny /= nl;
      nz /= nl;
      let vx = eye[0] - p[a], vy = eye[1] - p[a + 1], vz = eye[2] - p[a + 2];
      const vl = Math.sqrt(vx * vx + vy * vy + vz * vz) || 1;
      vx /= vl;
      vy /= vl;
      vz /= vl;
      let head = nx * vx + ny * vy + nz * vz;
      if (head < 0) {
        // Two-sided: light the side we see.
        nx = -nx;
        ny = -ny;
        nz = -nz;
        head = -head;
      }
      const diff = Math.abs(nx * lx + ny * ly + nz * lz);
      const hx = lx + vx, hy = ly + vy, hz = lz + vz;
      const hl = Math.sqrt(hx * hx + hy * hy + hz * hz) || 1;
      let spec = Math.max((nx * hx + ny * hy + nz * hz) / hl, 0);
      spec *= spec; // ^2
      spec *= spec; // ^4
      spec *= spec; // ^8
      spec *= spec; // ^16
      spec *= spec; // ^32
      let t = (strain[k] - lo) / span;
      t = t < 0 ? 0 : t > 1 ? 1 : t;
      const lower = t < 0.5;
      const a0 = lower ? c0 : c1;
      const a1 = lower ? c1 : c2;
      const u = lower ? 2 * t : 2 * t - 1;
      const light = AMBIENT + DIFFUSE * diff + HEADLIGHT * head;
      const glint = SPECULAR * spec;
      for (let d = 0; d < 3; d++) {
        const c = (a0[d] + (a1[d] - a0[d]) * u) * light + glint;
        out[q + d] = c >= 1 ? 255 : 255 * c + 0.5;
      }
      out[q + 3] = 255;
    }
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
      nrm[a] += nx;
      nrm[a + 1] += ny;
      nrm[a + 2] += nz;
      nrm[b] += nx;
      nrm[b + 1] += ny;
      nrm[b + 2] += nz;
      nrm[c] += nx;
      nrm[c + 1] += ny;
      nrm[c + 2] += nz;
    }
  }

  // One picture. `s`: width and height of the view in pixels (device
  // pixels, the drawing buffer's scale), vp (the view-projection matrix),
  // eye, pixels (the size on screen, in pixels, of a unit length at unit
  // distance), range (of the colour scale), showParticles, showSprings,
  // fullDetail (never the simplified mesh), whole (the canvas covers the
  // whole view, not only what is drawn), time (simulated, s: where moving
  // obstacles are). Null vp: the background only.
  draw(s) {
    const gl = this.gl;
    const c = this.canvas;
    const W = s.width, H = s.height;
    // Pinned particles' markers are the largest thing drawn around a
    // particle: 2.2 times the point size across.
    const size = Math.max(2, Math.min(8, (0.25 * H) / Math.max(this.side || 1, 1)));
    let r = { x: 0, y: 0, w: W, h: H };
    // Obstacles reach beyond the cloth (a floor, all of the view).
    if (!s.whole && this.n && s.vp && !this.solids.length) {
      r = drawnRegion(this.positions, this.n, s.vp, W, H, Math.ceil(1.1 * size) + 2, this.region);
    }
    this.region = r;
    const dpr = window.devicePixelRatio || 1;
    if (c.width !== r.w || c.height !== r.h) {
      c.width = r.w;
      c.height = r.h;
      c.style.width = `${r.w / dpr}px`;
      c.style.height = `${r.h / dpr}px`;
    }
    const placed = `translate(${r.x / dpr}px, ${r.y / dpr}px) scaleY(-1)`;
    if (placed !== this.placed) c.style.transform = this.placed = placed;
    gl.viewport(0, 0, c.width, c.height);
    // The view element's background (style.css, #gl): #1c1f24.
    gl.clearColor(28 / 255, 31 / 255, 36 / 255, 1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    if (!this.n || !s.vp) return;
    const dense = this.tri.length >= 3 * DENSE_TRIANGLES;
    if (!this.uploaded) {
      gl.bindBuffer(gl.ARRAY_BUFFER, this.posBuf);
      gl.bufferSubData(gl.ARRAY_BUFFER, 0, this.positions);
      if (!dense) {
        gl.bindBuffer(gl.ARRAY_BUFFER, this.normBuf);
        gl.bufferSubData(gl.ARRAY_BUFFER, 0, this.normals);
        gl.bindBuffer(gl.ARRAY_BUFFER, this.strainBuf);
        gl.bufferSubData(gl.ARRAY_BUFFER, 0, this.strain);
      }
      this.uploaded = true;
    }
    if (dense) {
      // The lighting depends on the eye and the colour scale's range: any
      // picture may change them.
      this.shade(s.eye, s.range);
      gl.bindBuffer(gl.ARRAY_BUFFER, this.colorBuf);
      gl.bufferSubData(gl.ARRAY_BUFFER, 0, this.colors);
    }
    // Simplified where that changes the picture by less than LOD_TOLERANCE
    // and COLOR_TOLERANCE (lod.js): only for the whole grid (not once it
    // tore) and unless full detail is asked.
    let count = this.tri.length;
    this.simplified = false;
    if (dense && !s.fullDetail && s.pixels > 0 && this.tri.length === 3 * this.fullTriangles) {
      const idx = this.lod.build(this.positions, this.colors, s.vp, s.pixels, LOD_TOLERANCE, COLOR_TOLERANCE);
      if (idx.length < count) {
        count = idx.length;
        this.simplified = true;
        gl.bindVertexArray(this.lodVao);
        gl.bufferSubData(gl.ELEMENT_ARRAY_BUFFER, 0, idx);
        gl.bindVertexArray(null);
      }
    }
    this.trianglesDrawn = count / 3;
    const vp = flipY(regionView(s.vp, r, W, H));
    gl.enable(gl.DEPTH_TEST);
    gl.disable(gl.CULL_FACE);
    this.drawSolids(s, vp);
    // Pushed back only where the springs are drawn over it (a slope-scaled
    // offset costs each triangle some work in software).
    if (s.showSprings) {
      gl.enable(gl.POLYGON_OFFSET_FILL);
      gl.polygonOffset(1, 1);
    }
    if (dense) {
      gl.useProgram(this.lit.prog);
      gl.uniformMatrix4fv(this.lit.u.uMVP, false, vp);
      gl.bindVertexArray(this.simplified ? this.lodVao : this.litVao);
    } else {
      gl.useProgram(this.mesh.prog);
      gl.uniformMatrix4fv(this.mesh.u.uMVP, false, vp);
      gl.uniform2f(this.mesh.u.uRange, s.range[0], s.range[1]);
      gl.uniform3f(this.mesh.u.uEye, s.eye[0], s.eye[1], s.eye[2]);
      gl.bindVertexArray(this.meshVao);
    }
    gl.drawElements(gl.TRIANGLES, count, this.indexType, 0);
    gl.disable(gl.POLYGON_OFFSET_FILL);

    const o = this.overlay;
    gl.useProgram(o.prog);
    gl.uniformMatrix4fv(o.u.uMVP, false, vp);
    gl.uniform4f(o.u.uPinColor, 1.0, 0.8, 0.1, 1.0);
    if (s.showSprings) {
      gl.uniform1i(o.u.uMode, 2);
      gl.uniform4f(o.u.uColor, 0.1, 0.1, 0.1, 1.0);
      gl.bindVertexArray(this.lineVao);
      gl.drawElements(gl.LINES, this.lineCount, gl.UNSIGNED_INT, 0);
    }
    gl.uniform1f(o.u.uSize, size);
    if (s.showParticles) {
      gl.uniform1i(o.u.uMode, 0);
      gl.uniform4f(o.u.uColor, 0.95, 0.95, 0.95, 1.0);
      gl.bindVertexArray(this.pointVao);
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
    // Hand the picture to the rasteriser now rather than when the page is
    // composited. A flush alone is not enough: ANGLE keeps a render pass
    // open across glFlush and submits it only when something waits on it
    // (the compositor's read of the canvas, in software). A fence has to be
    // submitted to be signalled, so with one the drawing starts here and
    // runs while the page does other work.
    if (this.fence) gl.deleteSync(this.fence);
    this.fence = gl.fenceSync(gl.SYNC_GPU_COMMANDS_COMPLETE, 0);
    gl.flush();
  }
}
