// The simplified mesh of static/lod.js, checked without a browser: its
// triangles tile the grid with no cracks, and the surface and colours they
// draw are within the tolerances of the full mesh's, checked against an
// independent reference at every particle and at random points in every
// cell.
//
//   node --test tests/e2e/lod.test.mjs

import { test } from "node:test";
import assert from "node:assert/strict";
import { AdaptiveMesh } from "../../static/lod.js";

const SIZES = [
  [2, 2],
  [3, 3],
  [4, 7],
  [10, 10],
  [15, 8],
  [33, 20],
  [64, 64],
  [65, 65],
];

// A grid at spacing h on z = 0 plus `bump`, particle k = j nx + i, and its
// colours (`paint`, RGB for each particle; alpha 255).
function grid(nx, ny, h, bump = () => 0, paint = () => [128, 128, 128]) {
  const p = new Float32Array(3 * nx * ny);
  const c = new Uint8Array(4 * nx * ny);
  for (let j = 0; j < ny; j++) {
    for (let i = 0; i < nx; i++) {
      const k = j * nx + i;
      p[3 * k] = i * h;
      p[3 * k + 1] = j * h;
      p[3 * k + 2] = bump(i, j);
      c.set([...paint(i, j), 255], 4 * k);
    }
  }
  return { p, c };
}

// Looking down the z axis from distance d at (cx, cy): w = d - z.
function camera(cx, cy, d, f) {
  return new Float64Array([f, 0, 0, 0, 0, f, 0, 0, 0, 0, 0, -1, -f * cx, -f * cy, 0, d]);
}

const ij = (k, nx) => [k % nx, Math.floor(k / nx)];

// Signed area, in cells, of a triangle of particles, in grid coordinates.
function gridArea(nx, a, b, c) {
  const [ai, aj] = ij(a, nx);
  const [bi, bj] = ij(b, nx);
  const [ci, cj] = ij(c, nx);
  return ((bi - ai) * (cj - aj) - (ci - ai) * (bj - aj)) / 2;
}

// Each edge's triangles: an edge inside the grid must be shared by exactly
// two triangles and one on its border belong to one. A T-junction (a
// vertex on another triangle's edge) or a crack leaves an inner edge with
// one triangle.
function checkWatertight(tri, nx, ny, label) {
  const edges = new Map();
  for (let t = 0; t < tri.length; t += 3) {
    for (let e = 0; e < 3; e++) {
      const a = tri[t + e];
      const b = tri[t + ((e + 1) % 3)];
      const key = Math.min(a, b) * nx * ny + Math.max(a, b);
      edges.set(key, (edges.get(key) || 0) + 1);
    }
  }
  for (const [key, n] of edges) {
    const a = Math.floor(key / (nx * ny));
    const b = key % (nx * ny);
    const [ai, aj] = ij(a, nx);
    const [bi, bj] = ij(b, nx);
    const border =
      (ai === bi && (ai === 0 || ai === nx - 1)) || (aj === bj && (aj === 0 || aj === ny - 1));
    assert.equal(n, border ? 1 : 2, `${label}: edge (${ai}, ${aj})-(${bi}, ${bj}) has ${n} triangles`);
  }
}

function checkTiles(tri, nx, ny, label) {
  let sum = 0;
  for (let t = 0; t < tri.length; t += 3) {
    const a = Math.abs(gridArea(nx, tri[t], tri[t + 1], tri[t + 2]));
    assert.ok(a > 0, `${label}: a degenerate triangle`);
    sum += a;
  }
  assert.equal(sum, (nx - 1) * (ny - 1), `${label}: the triangles' area`);
  checkWatertight(tri, nx, ny, label);
}

// The surface and colour of a triangle list at grid point (u, v):
// barycentric in the triangle that holds it, found by search.
function at(tri, nx, p, c, u, v) {
  for (let t = 0; t < tri.length; t += 3) {
    const [x0, y0] = ij(tri[t], nx);
    const [x1, y1] = ij(tri[t + 1], nx);
    const [x2, y2] = ij(tri[t + 2], nx);
    const det = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0);
    const l1 = ((u - x0) * (y2 - y0) - (x2 - x0) * (v - y0)) / det;
    const l2 = ((x1 - x0) * (v - y0) - (u - x0) * (y1 - y0)) / det;
    const l0 = 1 - l1 - l2;
    if (l0 < -1e-9 || l1 < -1e-9 || l2 < -1e-9) continue;
    const w = [l0, l1, l2];
    const k = [tri[t], tri[t + 1], tri[t + 2]];
    const pos = [0, 1, 2].map((d) => w.reduce((s, wi, e) => s + wi * p[3 * k[e] + d], 0));
    const col = [0, 1, 2].map((d) => w.reduce((s, wi, e) => s + wi * c[4 * k[e] + d], 0));
    return { pos, col };
  }
  throw new Error(`no triangle holds (${u}, ${v})`);
}

// The full mesh: each cell split along its p00-p11 diagonal.
function fullMesh(nx, ny) {
  const out = [];
  for (let j = 0; j + 1 < ny; j++) {
    for (let i = 0; i + 1 < nx; i++) {
      const k = j * nx + i;
      out.push(k, k + nx, k + nx + 1, k, k + nx + 1, k + 1);
    }
  }
  return out;
}

// The largest gap between the simplified and the full mesh, in pixels (at
// the full surface's depth) and in colour levels, over every particle and
// `samples` random points in every cell.
function gaps(tri, nx, ny, p, c, vp, pixels, samples, seed = 1) {
  let s = seed;
  const rand = () => ((s = (s * 16807) % 2147483647) - 1) / 2147483646;
  const full = fullMesh(nx, ny);
  // Which cell's two triangles: the full mesh's search, restricted.
  const fullAt = (u, v) => {
    const i = Math.min(Math.floor(u), nx - 2);
    const j = Math.min(Math.floor(v), ny - 2);
    const t = 6 * (j * (nx - 1) + i);
    return at(full.slice(t, t + 6), nx, p, c, u, v);
  };
  let geo = 0;
  let col = 0;
  const one = (u, v) => {
    const a = fullAt(u, v);
    const b = at(tri, nx, p, c, u, v);
    const w = vp[3] * a.pos[0] + vp[7] * a.pos[1] + vp[11] * a.pos[2] + vp[15];
    geo = Math.max(geo, (Math.hypot(a.pos[0] - b.pos[0], a.pos[1] - b.pos[1], a.pos[2] - b.pos[2]) * pixels) / w);
    for (let d = 0; d < 3; d++) col = Math.max(col, Math.abs(a.col[d] - b.col[d]));
  };
  for (let j = 0; j < ny; j++) for (let i = 0; i < nx; i++) one(i, j);
  for (let j = 0; j + 1 < ny; j++) {
    for (let i = 0; i + 1 < nx; i++) {
      one(i + 0.5, j + 0.5);
      for (let r = 0; r < samples; r++) one(i + rand(), j + rand());
    }
  }
  return { geo, col };
}

const TOL = 0.5;
const CTOL = 2;

test("a flat, evenly lit grid is drawn from its largest blocks, with no cracks", () => {
  for (const [nx, ny] of SIZES) {
    const { p, c } = grid(nx, ny, 0.05);
    const mesh = new AdaptiveMesh(nx, ny);
    const tri = mesh.build(p, c, camera(nx * 0.025, ny * 0.025, 3, 2.4), 400, TOL, CTOL);
    checkTiles(tri, nx, ny, `${nx} x ${ny}`);
    assert.ok(tri.length <= 6 * (nx - 1) * (ny - 1), `${nx} x ${ny}: more triangles than the full mesh`);
  }
  // 65 x 65: 64 cells a side, 8 x 8 blocks of 8 x 8 cells, two triangles each.
  const { p, c } = grid(65, 65, 0.05);
  const tri = new AdaptiveMesh(65, 65).build(p, c, camera(1.6, 1.6, 3, 2.4), 400, TOL, CTOL);
  assert.equal(tri.length / 3, 128);
  // 64 x 64: 63 cells a side, the last block of each row and column cut to
  // 7 cells: still 8 x 8 blocks, against the full mesh's 7938 triangles.
  const g = grid(64, 64, 0.05);
  const t64 = new AdaptiveMesh(64, 64).build(g.p, g.c, camera(1.6, 1.6, 3, 2.4), 400, TOL, CTOL);
  assert.equal(t64.length / 3, 128);
});

// Bumps and a colour ramp that leave parts of the grid simple and others not.
const bumpy = (nx, ny) => ({
  bump: (i, j) => 0.04 * Math.exp(-((i - 0.3 * nx) ** 2 + (j - 0.6 * ny) ** 2) / 6) + 0.0004 * Math.sin(0.7 * i),
  // Warmer towards j = 0, like the strain near a pinned edge.
  paint: (i, j) => {
    const t = Math.exp(-j / 8);
    return [Math.round(60 + 180 * t), 120, Math.round(200 - 150 * t)];
  },
});

test("the simplified surface and colours are within the tolerances everywhere, with no cracks", () => {
  for (const [nx, ny] of SIZES) {
    const { bump, paint } = bumpy(nx, ny);
    const { p, c } = grid(nx, ny, 0.05, bump, paint);
    const vp = camera(nx * 0.025, ny * 0.025, 2.5, 2.4);
    const mesh = new AdaptiveMesh(nx, ny);
    const tri = mesh.build(p, c, vp, 384, TOL, CTOL);
    const label = `${nx} x ${ny}`;
    checkTiles(tri, nx, ny, label);
    const g = gaps(tri, nx, ny, p, c, vp, 384, 3);
    assert.ok(g.geo <= TOL * (1 + 1e-6), `${label}: ${g.geo} px from the full mesh`);
    assert.ok(g.col <= CTOL + 1e-6, `${label}: ${g.col} colour levels from the full mesh`);
    if (nx >= 33) {
      // Both simplified and not: fewer triangles than the full mesh, but
      // the bump and the ramp kept some at full resolution, and blocks
      // of different sizes meet (fans).
      console.log(`${label}: ${tri.length / 3} of ${2 * (nx - 1) * (ny - 1)} triangles; ${g.geo.toFixed(3)} px, ${g.col.toFixed(2)} levels`);
      assert.ok(tri.length < 6 * (nx - 1) * (ny - 1) * 0.75, `${label}: ${tri.length / 3} triangles`);
      const loose = mesh.build(p, c, vp, 384, 1e9, 1e9);
      assert.ok(tri.length > 1.2 * loose.length, `${label}: the tolerances made no difference`);
    }
  }
});

test("checked against the reference, a wrong tolerance test would be caught", () => {
  // The same grid simplified with a looser tolerance is farther than TOL
  // from the full mesh somewhere: the reference sees it.
  const [nx, ny] = [33, 20];
  const { bump, paint } = bumpy(nx, ny);
  const { p, c } = grid(nx, ny, 0.05, bump, paint);
  const vp = camera(nx * 0.025, ny * 0.025, 2.5, 2.4);
  const tri = new AdaptiveMesh(nx, ny).build(p, c, vp, 384, 4 * TOL, 4 * CTOL);
  const g = gaps(tri, nx, ny, p, c, vp, 384, 3);
  assert.ok(g.geo > TOL || g.col > CTOL, `${g.geo} px, ${g.col} levels`);
});

test("with no tolerance a bumpy grid keeps every triangle of the full mesh", () => {
  for (const [nx, ny] of SIZES) {
    const { p, c } = grid(nx, ny, 0.05, (i, j) => 0.01 * ((i * 7 + j * 13) % 5), (i) => [i % 3 ? 40 : 200, 90, 90]);
    const tri = new AdaptiveMesh(nx, ny).build(p, c, camera(1, 1, 2.5, 2.4), 384, 0, 0);
    const key = (t, o) => [t[o], t[o + 1], t[o + 2]].sort((a, b) => a - b).join(",");
    const got = new Set();
    for (let t = 0; t < tri.length; t += 3) got.add(key(tri, t));
    const want = fullMesh(nx, ny);
    const full = new Set();
    for (let t = 0; t < want.length; t += 3) full.add(key(want, t));
    assert.deepEqual([...got].sort(), [...full].sort(), `${nx} x ${ny}`);
  }
});

test("one particle's colour, or one particle behind the eye, keeps the mesh fine around it", () => {
  const [nx, ny] = [33, 33];
  const k = 17 * nx + 11;
  const { p, c } = grid(nx, ny, 0.05);
  c[4 * k] += 5;
  const vp = camera(0.8, 0.8, 3, 2.4);
  const vertices = (tri) => new Set(tri);
  const tri = new AdaptiveMesh(nx, ny).build(p, c, vp, 400, TOL, CTOL);
  checkTiles(tri, nx, ny, "colour");
  assert.ok(vertices(tri).has(k), "the odd particle is a vertex");
  assert.ok(tri.length < 600, `and the rest is simplified (${tri.length / 3} triangles)`);
  const q = grid(nx, ny, 0.05);
  q.p[3 * k + 2] = 5; // past the eye at z = 3
  const behind = new AdaptiveMesh(nx, ny).build(q.p, q.c, vp, 400, TOL, CTOL);
  checkTiles(behind, nx, ny, "behind");
  assert.ok(vertices(behind).has(k));
});

// A grid the mesh must refine for a check named `check` (a method of
// AdaptiveMesh): with it, within `tol` of the full mesh everywhere; with it
// always passing, more than `over` pixels off somewhere.
function needsCheck(nx, ny, bump, vp, pixels, tol, check, over, samples) {
  const { p, c } = grid(nx, ny, 0.05, bump);
  const tri = new AdaptiveMesh(nx, ny).build(p, c, vp, pixels, tol, CTOL);
  checkTiles(tri, nx, ny, "checked");
  const g = gaps(tri, nx, ny, p, c, vp, pixels, samples).geo;
  assert.ok(g <= tol * (1 + 1e-6), `${g} px from the full mesh`);
  const unchecked = new AdaptiveMesh(nx, ny);
  unchecked[check] = () => true;
  const bad = unchecked.build(p, c, vp, pixels, tol, CTOL);
  checkTiles(bad, nx, ny, "unchecked");
  const gb = gaps(bad, nx, ny, p, c, vp, pixels, samples).geo;
  assert.ok(gb > over, `${check} was needed (${gb} px without it)`);
}

test("a block that passes as two triangles but not as a fan is split", () => {
  // Flat, with a tolerance of 1 px, but for particle (1, 1), 5 px out, which
  // keeps the cells around it fine and so makes the block of 8 x 8 cells at
  // (8, 0) a fan; and a spike in that block, 0.9 px up at its centre
  // (12, 4) and 0.9 px down beside it. As two triangles the block is within
  // the tolerance; as a fan through its centre the particle beside it is
  // 0.9 + 0.675 px off.
  const [nx, ny] = [33, 33];
  const d = 3;
  const pixels = 400;
  const tol = 1;
  const px = (x) => (x * tol * d) / pixels;
  const bump = (i, j) => (i === 1 && j === 1 ? px(5) : i === 12 && j === 4 ? px(0.9) : i === 13 && j === 4 ? -px(0.9) : 0);
  // Without the fans' own check the fan stays, and the reference sees it.
  needsCheck(nx, ny, bump, camera(0.8, 0.8, d, 2.4), pixels, tol, "fanFits", 1.5 * tol, 2);
});

test("a block cut by the grid is checked where its diagonal crosses the full mesh", () => {
  // 20 x 20: 19 cells a side, so the blocks at i = 16 are cut to 3 x 8.
  // In the one at (16, 0) the particles lie exactly on its two triangles,
  // flat on one side of its diagonal and rising on the other
  // (z = Z (u / 3 - v / 8) where that is positive), but the full mesh joins
  // particles across the fold: where the diagonal crosses row 4 it is
  // Z / 12 above it, 3 px here.
  const [nx, ny] = [20, 20];
  const d = 3;
  const pixels = 400;
  const Z = (36 * d) / pixels;
  const bump = (i, j) => (i >= 16 && j <= 8 ? Z * Math.max(0, (i - 16) / 3 - j / 8) : 0);
  // Checked at its particles alone, the cut block would pass.
  needsCheck(nx, ny, bump, camera(0.5, 0.5, d, 2.4), pixels, TOL, "fullNear", 3 * TOL, 4);
});

test("a fan is checked where its anti-diagonal edges cross the cells", () => {
  // 9 x 9, a tolerance of 1 px. Particle (1, 1), 5 px out, keeps the cells
  // left of the block of 2 x 2 cells at (2, 0) fine, so that block is a
  // fan through (2, 1). In it the centre (3, 1) is 0.9 px down and
  // (3, 0) and (4, 1) are 0.9 px up: as two triangles and as a fan every
  // particle is within 1 px, but the fan's edge from (3, 1) to (4, 0)
  // crosses cell (3, 0) at its centre, where the full mesh is 0.9 px up
  // and the fan 0.45 px down.
  const d = 3;
  const pixels = 400;
  const tol = 1;
  const px = (x) => (x * tol * d) / pixels;
  const at = { "1,1": 5, "3,1": -0.9, "3,0": 0.9, "4,1": 0.9 };
  const bump = (i, j) => px(at[`${i},${j}`] || 0);
  needsCheck(9, 9, bump, camera(0.2, 0.2, d, 2.4), pixels, tol, "fanCentres", 1.2 * tol, 1);
});
