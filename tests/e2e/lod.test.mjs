// The half-resolution mesh of static/lod.js, checked without a browser:
// its triangles cover the grid, every particle is on it or measured against
// it, and coarseError is the distance to the coarse surface computed
// independently (barycentric interpolation in the coarse triangles).
//
//   node --test tests/e2e/lod.test.mjs

import { test } from "node:test";
import assert from "node:assert/strict";
import { coarseError, coarseTriangles, leftOut } from "../../static/lod.js";

const SIZES = [
  [3, 3],
  [4, 7],
  [10, 10],
  [15, 8],
  [64, 64],
  [65, 33],
];

// A grid at spacing h on z = 0 (plus `bump`), particle k = j nx + i.
function grid(nx, ny, h, bump = () => 0) {
  const p = new Float64Array(3 * nx * ny);
  for (let j = 0; j < ny; j++) {
    for (let i = 0; i < nx; i++) {
      const k = 3 * (j * nx + i);
      p[k] = i * h;
      p[k + 1] = j * h;
      p[k + 2] = bump(i, j);
    }
  }
  return p;
}

// Looking down the z axis from distance d at the grid's centre: w = d - z.
function camera(cx, cy, d, f) {
  // Column-major: x' = f (x - cx), y' = f (y - cy), w = d - z.
  return new Float64Array([f, 0, 0, 0, 0, f, 0, 0, 0, 0, 0, -1, -f * cx, -f * cy, 0, d]);
}

function area(p, a, b, c) {
  const u = [p[3 * b] - p[3 * a], p[3 * b + 1] - p[3 * a + 1]];
  const v = [p[3 * c] - p[3 * a], p[3 * c + 1] - p[3 * a + 1]];
  return Math.abs(u[0] * v[1] - u[1] * v[0]) / 2;
}

test("the coarse triangles tile the same rectangle as the full ones, a quarter as many", () => {
  for (const [nx, ny] of SIZES) {
    const tri = coarseTriangles(nx, ny);
    const p = grid(nx, ny, 0.1);
    let sum = 0;
    for (let t = 0; t < tri.length; t += 3) {
      const a = area(p, tri[t], tri[t + 1], tri[t + 2]);
      assert.ok(a > 0, `${nx} x ${ny}: a degenerate triangle`);
      sum += a;
    }
    const whole = (nx - 1) * (ny - 1) * 0.01;
    assert.ok(Math.abs(sum - whole) < 1e-9 * whole, `${nx} x ${ny}: area ${sum} against ${whole}`);
    const qx = Math.ceil((nx - 1) / 2);
    const qy = Math.ceil((ny - 1) / 2);
    assert.equal(tri.length / 3, 2 * qx * qy, `${nx} x ${ny}`);
  }
  assert.equal(coarseTriangles(2, 9), null);
  assert.equal(coarseTriangles(9, 2), null);
});

test("every particle is a coarse vertex or left out, never both", () => {
  for (const [nx, ny] of SIZES) {
    const used = new Set(coarseTriangles(nx, ny));
    const out = leftOut(nx, ny);
    const seen = new Set();
    for (let t = 0; t < out.length; t += 3) {
      const [k, a, b] = [out[t], out[t + 1], out[t + 2]];
      assert.ok(!used.has(k), `${nx} x ${ny}: ${k} is on the coarse mesh and left out`);
      assert.ok(used.has(a) && used.has(b), `${nx} x ${ny}: ${k}'s ends are not coarse vertices`);
      assert.ok(!seen.has(k));
      seen.add(k);
    }
    assert.equal(used.size + seen.size, nx * ny, `${nx} x ${ny}`);
  }
});

test("a flat grid at uniform spacing loses nothing at half resolution", () => {
  for (const [nx, ny] of SIZES) {
    const p = grid(nx, ny, 0.05);
    const vp = camera((nx - 1) * 0.025, (ny - 1) * 0.025, 3, 2.4);
    assert.ok(coarseError(p, leftOut(nx, ny), vp, 400) < 1e-9, `${nx} x ${ny}`);
  }
});

// The reference: each left-out particle against the coarse triangle that
// holds its (i, j), interpolated barycentrically there.
function reference(p, nx, ny, vp, pixels) {
  const line = (n) => {
    const out = [];
    for (let i = 0; i < n; i += 2) out.push(i);
    if (out[out.length - 1] !== n - 1) out.push(n - 1);
    return out;
  };
  const is = line(nx);
  const js = line(ny);
  const at = (i, j) => [0, 1, 2].map((d) => p[3 * (j * nx + i) + d]);
  let worst = 0;
  for (let j = 0; j < ny; j++) {
    for (let i = 0; i < nx; i++) {
      if (is.includes(i) && js.includes(j)) continue;
      const a = is.findLastIndex((x) => x <= i && x < nx - 1);
      const b = js.findLastIndex((y) => y <= j && y < ny - 1);
      const [i0, i1, j0, j1] = [is[a], is[a + 1], js[b], js[b + 1]];
      const u = (i - i0) / (i1 - i0);
      const v = (j - j0) / (j1 - j0);
      const p00 = at(i0, j0), p10 = at(i1, j0), p01 = at(i0, j1), p11 = at(i1, j1);
      // The split along p00-p11: (p00, p01, p11) where v >= u, else (p00, p11, p10).
      const q = [0, 1, 2].map((d) =>
        v >= u ? p00[d] * (1 - v) + p01[d] * (v - u) + p11[d] * u : p00[d] * (1 - u) + p10[d] * (u - v) + p11[d] * v,
      );
      const x = at(i, j);
      const w = vp[3] * x[0] + vp[7] * x[1] + vp[11] * x[2] + vp[15];
      const e = (Math.hypot(x[0] - q[0], x[1] - q[1], x[2] - q[2]) * pixels) / w;
      worst = Math.max(worst, e);
    }
  }
  return worst;
}

test("coarseError is the largest distance to the coarse surface, in pixels at the particle's depth", () => {
  for (const [nx, ny] of SIZES) {
    const bump = (i, j) => 0.01 * Math.sin(1.3 * i) * Math.cos(0.7 * j) + 0.002 * ((i * 7 + j * 13) % 5);
    const p = grid(nx, ny, 0.05, bump);
    const vp = camera((nx - 1) * 0.025, (ny - 1) * 0.025, 2.5, 2.4);
    const got = coarseError(p, leftOut(nx, ny), vp, 384);
    const want = reference(p, nx, ny, vp, 384);
    assert.ok(want > 0.1, `${nx} x ${ny}: the bumps should show (${want})`);
    assert.ok(Math.abs(got - want) < 1e-9 * want, `${nx} x ${ny}: ${got} against ${want}`);
  }
});

test("coarseError stops once a particle is past the limit, and refuses a particle behind the eye", () => {
  const [nx, ny] = [20, 20];
  const p = grid(nx, ny, 0.05, (i, j) => 0.02 * ((i + j) % 2));
  const vp = camera(0.5, 0.5, 2, 2.4);
  const full = coarseError(p, leftOut(nx, ny), vp, 400);
  assert.ok(full > 1);
  const early = coarseError(p, leftOut(nx, ny), vp, 400, 0.5);
  assert.ok(early > 0.5 && early <= full);
  const behind = camera(0.5, 0.5, -1, 2.4);
  assert.equal(coarseError(p, leftOut(nx, ny), behind, 400), Infinity);
});
