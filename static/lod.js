// The cloth's mesh at half resolution, and how far it is from the full one.
//
// A software rasteriser (SwiftShader, in a browser without a GPU) spends
// much of a dense cloth's drawing time per triangle rather than per pixel:
// a 64 x 64 grid drawn with a quarter of its 7938 triangles, over the same
// pixels, takes about half the time (README, "Drawing rate"). The
// half-resolution mesh keeps every other
// particle in each direction (and the last row and column), a quarter of the
// triangles, split along the same diagonal as the full mesh.
//
// Each particle it leaves out lies, in the full mesh, on a vertex; in the
// coarse mesh its place is the midpoint of the coarse edge or diagonal it
// sits on. Both meshes are flat between their vertices, so the farthest the
// two surfaces get apart is at one of those particles: coarseError measures
// exactly that, on screen. Where it is under a pixel the two pictures have
// the same outline to within that, and the colours (lit per particle, every
// particle, sampled through a texture) do not change at all.

// The coarse grid's indices along a side of n particles: 0, 2, 4, ... and n - 1.
function coarseLine(n) {
  const out = [];
  for (let i = 0; i < n; i += 2) out.push(i);
  if (out[out.length - 1] !== n - 1) out.push(n - 1);
  return out;
}

// The half-resolution triangles of an nx * ny grid (particle k = j nx + i),
// each quad split along p00-p11 as the full mesh is; null where the grid is
// too small to halve.
export function coarseTriangles(nx, ny) {
  if (nx < 3 || ny < 3) return null;
  const is = coarseLine(nx);
  const js = coarseLine(ny);
  const out = [];
  for (let b = 0; b + 1 < js.length; b++) {
    for (let a = 0; a + 1 < is.length; a++) {
      const p00 = js[b] * nx + is[a];
      const p10 = js[b] * nx + is[a + 1];
      const p01 = js[b + 1] * nx + is[a];
      const p11 = js[b + 1] * nx + is[a + 1];
      out.push(p00, p01, p11, p00, p11, p10);
    }
  }
  return out;
}

// The particles the coarse mesh leaves out, as triples (k, a, b): particle k
// and the two coarse vertices whose midpoint is k's place on the coarse
// surface.
export function leftOut(nx, ny) {
  const onI = (i) => i % 2 === 0 || i === nx - 1;
  const onJ = (j) => j % 2 === 0 || j === ny - 1;
  const out = [];
  for (let j = 0; j < ny; j++) {
    for (let i = 0; i < nx; i++) {
      const k = j * nx + i;
      if (onI(i) && onJ(j)) continue;
      if (!onI(i) && onJ(j)) out.push(k, k - 1, k + 1);
      else if (onI(i)) out.push(k, k - nx, k + nx);
      else out.push(k, k - nx - 1, k + nx + 1);
    }
  }
  return Int32Array.from(out);
}

// The largest distance, in pixels, between a left-out particle and its place
// on the coarse surface, with `pixels` the screen size in pixels of a unit
// length at unit distance (half the drawing buffer's height over the tangent
// of half the field of view) and `vp` the view-projection matrix (column
// major; its fourth row gives each point's distance along the view). The 3D
// distance is used, not only its part across the screen, so that a change in
// depth counts too. Stops early, returning a value over `limit`, once one
// particle is farther than that; Infinity where a particle is at or behind
// the eye.
export function coarseError(positions, triples, vp, pixels, limit = Infinity) {
  const p = positions;
  let worst = 0;
  for (let t = 0; t < triples.length; t += 3) {
    const k = 3 * triples[t];
    const a = 3 * triples[t + 1];
    const b = 3 * triples[t + 2];
    const x = p[k], y = p[k + 1], z = p[k + 2];
    const w = vp[3] * x + vp[7] * y + vp[11] * z + vp[15];
    if (!(w > 0)) return Infinity;
    const dx = x - 0.5 * (p[a] + p[b]);
    const dy = y - 0.5 * (p[a + 1] + p[b + 1]);
    const dz = z - 0.5 * (p[a + 2] + p[b + 2]);
    const e = (Math.sqrt(dx * dx + dy * dy + dz * dz) * pixels) / w;
    if (e > worst) {
      worst = e;
      if (worst > limit) return worst;
    }
  }
  return worst;
}
