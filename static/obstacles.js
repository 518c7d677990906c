// The spec's obstacles as triangle meshes for gl.js: plane (a square patch
// around its point), sphere, axis-aligned box and capsule. Each mesh is
// built once, at t = 0; a moving obstacle is drawn shifted by its
// velocity times the frame's simulated time.

const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
const unit = (a) => {
  const l = Math.hypot(a[0], a[1], a[2]) || 1;
  return [a[0] / l, a[1] / l, a[2] / l];
};

// Two unit vectors that complete `n` to an orthonormal frame.
function frame(n) {
  const t = Math.abs(n[1]) < 0.9 ? [0, 1, 0] : [1, 0, 0];
  const u = unit(cross(t, n));
  return [u, cross(n, u)];
}

class Builder {
  constructor() {
    this.pos = [];
    this.nrm = [];
    this.idx = [];
  }
  vertex(p, n) {
    this.pos.push(p[0], p[1], p[2]);
    this.nrm.push(n[0], n[1], n[2]);
    return this.pos.length / 3 - 1;
  }
  quad(a, b, c, d) {
    this.idx.push(a, b, c, a, c, d);
  }
}

// A latitude-longitude ball of `radius`: the upper half around `top`, the
// lower around `bottom` (the same point for a sphere; a capsule's ends),
// with `axis` pointing from bottom to top.
function ball(m, bottom, top, axis, radius) {
  const [u, w] = frame(axis);
  const rings = 16, segments = 32;
  const first = m.pos.length / 3;
  let rows = 0;
  for (let r = 0; r <= rings; r++) {
    const lat = -Math.PI / 2 + (Math.PI * r) / rings;
    // The equator twice when the ends differ: once per end (the cylinder).
    const centres = r === rings / 2 ? [bottom, top] : [lat < 0 ? bottom : top];
    for (const c of centres) {
      for (let s = 0; s <= segments; s++) {
        const lon = (2 * Math.PI * s) / segments;
        const ca = Math.cos(lat), sa = Math.sin(lat), co = Math.cos(lon), so = Math.sin(lon);
        const n = [0, 1, 2].map((k) => ca * (co * u[k] + so * w[k]) + sa * axis[k]);
        m.vertex([c[0] + radius * n[0], c[1] + radius * n[1], c[2] + radius * n[2]], n);
      }
      rows++;
    }
  }
  const stride = segments + 1;
  for (let r = 0; r + 1 < rows; r++) {
    for (let s = 0; s < segments; s++) {
      const a = first + r * stride + s;
      m.quad(a, a + 1, a + 1 + stride, a + stride);
    }
  }
}

function box(m, lo, hi) {
  for (let axis = 0; axis < 3; axis++) {
    for (const side of [0, 1]) {
      const n = [0, 0, 0];
      n[axis] = side ? 1 : -1;
      const [a1, a2] = [(axis + 1) % 3, (axis + 2) % 3];
      const corner = (s, t) => {
        const p = [0, 0, 0];
        p[axis] = side ? hi[axis] : lo[axis];
        p[a1] = s ? hi[a1] : lo[a1];
        p[a2] = t ? hi[a2] : lo[a2];
        return m.vertex(p, n);
      };
      m.quad(corner(0, 0), corner(1, 0), corner(1, 1), corner(0, 1));
    }
  }
}

function plane(m, point, normal, half) {
  const n = unit(normal);
  const [u, w] = frame(n);
  const at = (s, t) => m.vertex([0, 1, 2].map((k) => point[k] + half * (s * u[k] + t * w[k])), n);
  m.quad(at(-1, -1), at(1, -1), at(1, 1), at(-1, 1));
}

// Meshes for `obstacles` (the spec's list); `extent`: the cloth's size, m,
// which sets how far a plane is drawn.
export function obstacleMeshes(obstacles, extent) {
  const out = [];
  for (const o of obstacles || []) {
    const m = new Builder();
    if (o.shape === "plane") plane(m, o.point, o.normal, Math.max(2, 2 * extent));
    else if (o.shape === "sphere") ball(m, o.center, o.center, [0, 1, 0], o.radius);
    else if (o.shape === "box") box(m, o.min, o.max);
    else if (o.shape === "capsule") {
      const d = sub(o.b, o.a);
      ball(m, o.a, o.b, Math.hypot(d[0], d[1], d[2]) > 0 ? unit(d) : [0, 1, 0], o.radius);
    } else continue;
    out.push({
      shape: o.shape,
      positions: new Float32Array(m.pos),
      normals: new Float32Array(m.nrm),
      indices: new Uint32Array(m.idx),
      velocity: o.velocity || [0, 0, 0],
    });
  }
  return out;
}
