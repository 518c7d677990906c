// The cloth's mesh, simplified where that changes the picture by less than
// the eye can see.
//
// A software rasteriser (SwiftShader, in a browser without a GPU) spends
// much of a dense cloth's drawing time per triangle rather than per pixel
// (docs/viewer.md, "Drawing rate"). Most of a cloth is smooth at any one moment, and
// there a few large triangles draw the same picture as many small ones.
//
// The grid's cells (a cell is the square between four neighbouring
// particles, split along its p00-p11 diagonal into two triangles, as the
// full mesh is) are grouped into square blocks of 2^L cells a side, up to
// 2^MAX_LEVEL, aligned on multiples of their size: a quadtree. A block is
// drawn as two triangles, split along its own p00-p11 diagonal, when every
// particle in it (its edges included) lies within `tol` pixels of that
// surface, in 3D, scaled to pixels at the particle's depth, and its colour
// (lit per particle on the CPU) within `ctol` levels (of 255) of the colour
// interpolated there. Otherwise its four quarters are tried, down to single
// cells, which are the full mesh's own triangles.
//
// Why that bounds the whole picture: the full mesh's triangles each lie
// inside one of a square block's two triangles (the block's diagonal runs
// along its cells' diagonals), and both surfaces are flat on each of them, so
// their distance is largest at a particle. The same holds for colour, which
// both interpolate linearly.
//
// Where the grid's cells do not divide into whole blocks, the last block of
// a row or column is cut to the grid: a rectangle of W x H cells. Its
// diagonal does not run along its cells' diagonals, so it is checked also
// where that diagonal crosses the full mesh's lines (columns, rows and the
// cells' diagonals): both surfaces are flat between those points.
//
// Neighbouring blocks may differ in size. Where a block meets smaller ones,
// their corners lie on its edge; drawn as two triangles it would leave
// cracks there. So the blocks are balanced first (neighbours differ by one
// level at most: a larger block is split until that holds), and a block
// with smaller neighbours is drawn as a fan from its centre particle through
// its corners and the midpoints of the edges it shares with them. The fan's
// edges run along grid lines and diagonals, and cross the full mesh's
// triangles only at particles and at the centres of the cells on its
// anti-diagonal, so a fan is checked at both (a cell centre is on the full
// mesh's diagonal, at the mean of its ends); a fan that fails is split too,
// and so is a cut block with smaller neighbours.

export const MAX_LEVEL = 3;

export class AdaptiveMesh {
  // An nx x ny grid of particles, particle k = j nx + i.
  constructor(nx, ny, maxLevel = MAX_LEVEL) {
    this.nx = nx;
    this.ny = ny;
    this.cx = Math.max(0, nx - 1);
    this.cy = Math.max(0, ny - 1);
    this.maxLevel = maxLevel;
    const cells = this.cx * this.cy;
    // Each cell's leaf, and that leaf's level.
    this.cellLeaf = new Int32Array(cells);
    this.cellLevel = new Int8Array(cells);
    // The leaves: corner cell, level, and whether still a leaf (a split
    // one is not). Each split adds at most four to at most 4/3 of the cells.
    const most = 2 * cells + 64;
    this.leafI = new Int32Array(most);
    this.leafJ = new Int32Array(most);
    this.leafL = new Int8Array(most);
    this.leafLive = new Uint8Array(most);
    // The split edges a leaf's fan was last found good with (-1: none).
    this.leafFan = new Int8Array(most);
    this.leaves = 0;
    const Index = nx * ny <= 65536 ? Uint16Array : Uint32Array;
    // Never more than the full mesh: a fan has at most 8 triangles and
    // covers at least 4 cells (8 triangles of the full mesh).
    this.indices = new Index(6 * cells);
    this.count = 0;
    this.ring = new Int32Array(9);
    // Leaves to (re)consider: new ones, and the neighbours of split ones.
    this.work = [];
  }

  // The triangles for this picture (a view into this.indices, three
  // particle indices each): positions (3 per particle), colors (RGBA bytes,
  // 4 per particle), vp (the view-projection matrix, column major: its
  // fourth row gives each point's distance along the view), pixels (the size
  // in pixels of a unit length at unit distance), tol (pixels) and ctol
  // (colour levels). Where a particle is at or behind the eye nothing near
  // it is simplified.
  build(positions, colors, vp, pixels, tol, ctol) {
    this.p = positions;
    this.c = colors;
    this.vp = vp;
    this.limit = tol / pixels;
    this.ctol = ctol;
    this.leaves = 0;
    const S = 1 << this.maxLevel;
    for (let j0 = 0; j0 < this.cy; j0 += S) {
      for (let i0 = 0; i0 < this.cx; i0 += S) this.visit(i0, j0, this.maxLevel);
    }
    // Balance and check the fans, until nothing is split: a split may
    // unbalance its neighbours or change their fans.
    while (this.work.length) this.settle(this.work.pop());
    this.emit();
    return this.indices.subarray(0, this.count);
  }

  // Leaves for the block of 2^L cells a side at cell (i0, j0), as large as
  // pass the test. A block reaching past the grid is cut to the grid: a
  // rectangle of W x H cells.
  visit(i0, j0, L) {
    if (i0 >= this.cx || j0 >= this.cy) return;
    const S = 1 << L;
    if (L === 0 || this.fits(i0, j0, Math.min(S, this.cx - i0), Math.min(S, this.cy - j0))) {
      this.addLeaf(i0, j0, L);
      return;
    }
    this.quarters(i0, j0, L);
  }

  // Visit the four quarters of the block of 2^L cells a side at (i0, j0).
  quarters(i0, j0, L) {
    const h = 1 << (L - 1);
    this.visit(i0, j0, L - 1);
    this.visit(i0 + h, j0, L - 1);
    this.visit(i0, j0 + h, L - 1);
    this.visit(i0 + h, j0 + h, L - 1);
  }

  addLeaf(i0, j0, L) {
    const id = this.leaves++;
    this.leafI[id] = i0;
    this.leafJ[id] = j0;
    this.leafL[id] = L;
    this.leafLive[id] = 1;
    this.leafFan[id] = -1;
    const S = 1 << L;
    const cx = this.cx;
    const i1 = Math.min(i0 + S, cx);
    const j1 = Math.min(j0 + S, this.cy);
    for (let j = j0; j < j1; j++) {
      this.cellLevel.fill(L, j * cx + i0, j * cx + i1);
      this.cellLeaf.fill(id, j * cx + i0, j * cx + i1);
    }
    this.work.push(id);
  }

  // Replace a leaf by its four quarters, each tested again, and have its
  // neighbours looked at again.
  split(id) {
    this.leafLive[id] = 0;
    const i0 = this.leafI[id];
    const j0 = this.leafJ[id];
    const L = this.leafL[id];
    const { cx, cy, cellLeaf, work } = this;
    const i1 = Math.min(i0 + (1 << L), cx);
    const j1 = Math.min(j0 + (1 << L), cy);
    const near = (at) => {
      const n = cellLeaf[at];
      if (work[work.length - 1] !== n) work.push(n);
    };
    for (let i = i0; i < i1; i++) {
      if (j0 > 0) near((j0 - 1) * cx + i);
      if (j1 < cy) near(j1 * cx + i);
    }
    for (let j = j0; j < j1; j++) {
      if (i0 > 0) near(j * cx + i0 - 1);
      if (i1 < cx) near(j * cx + i1);
    }
    this.quarters(i0, j0, L);
  }

  // The smallest level among the cells across one edge of a block of
  // 2^L cells a side, cut to the grid (127 at the grid's border): side 0
  // below (j0 - 1), 1 right, 2 above, 3 left.
  across(i0, j0, L, side) {
    const { cx, cy, cellLevel } = this;
    const i1 = Math.min(i0 + (1 << L), cx);
    const j1 = Math.min(j0 + (1 << L), cy);
    let lo = 127;
    if (side === 0 || side === 2) {
      const j = side === 0 ? j0 - 1 : j1;
      if (j < 0 || j >= cy) return lo;
      for (let i = i0, at = j * cx + i0; i < i1; i++, at++) if (cellLevel[at] < lo) lo = cellLevel[at];
    } else {
      const i = side === 3 ? i0 - 1 : i1;
      if (i < 0 || i >= cx) return lo;
      for (let j = j0, at = j0 * cx + i; j < j1; j++, at += cx) if (cellLevel[at] < lo) lo = cellLevel[at];
    }
    return lo;
  }

  // Whether the block of 2^L cells a side at (i0, j0) is cut by the grid.
  cut(i0, j0, L) {
    return i0 + (1 << L) > this.cx || j0 + (1 << L) > this.cy;
  }

  // Split a leaf with a neighbour two or more levels smaller, or whose fan
  // (if it has smaller neighbours) fails or cannot be drawn.
  settle(id) {
    const L = this.leafL[id];
    if (!this.leafLive[id] || L < 1) return;
    const i0 = this.leafI[id];
    const j0 = this.leafJ[id];
    if (L >= 2) {
      for (let side = 0; side < 4; side++) {
        if (this.across(i0, j0, L, side) < L - 1) {
          this.split(id);
          return;
        }
      }
    }
    const m = this.splitEdges(i0, j0, L);
    if (!m || m === this.leafFan[id]) return;
    // A block cut by the grid has no centre for a fan of aligned edges.
    if (this.cut(i0, j0, L) || !this.fanFits(i0, j0, 1 << L, m)) this.split(id);
    else this.leafFan[id] = m;
  }

  // Which edges of a leaf meet smaller leaves (bit `side` set, sides as in
  // across()); after balancing, each such edge's midpoint is their corner.
  splitEdges(i0, j0, L) {
    let m = 0;
    for (let side = 0; side < 4; side++) if (this.across(i0, j0, L, side) < L) m |= 1 << side;
    return m;
  }

  // The boundary of a block with split edges `m`, counter-clockwise in
  // (i, j) from its corner (0, 0): its corners and the midpoints of the
  // split edges, as particle indices into this.ring; returns their number.
  fanRing(i0, j0, S, m) {
    const nx = this.nx;
    const h = S >> 1;
    const k = j0 * nx + i0;
    const r = this.ring;
    let n = 0;
    r[n++] = k;
    if (m & 1) r[n++] = k + h;
    r[n++] = k + S;
    if (m & 2) r[n++] = k + S + h * nx;
    r[n++] = k + S + S * nx;
    if (m & 4) r[n++] = k + h + S * nx;
    r[n++] = k + S * nx;
    if (m & 8) r[n++] = k + h * nx;
    return n;
  }

  // Whether the full mesh's point at position (x, y, z) with colour
  // (r, g, b) is within the tolerances of the simplified surface there: the
  // point at weights (wc, wa, wb) of particles (kc, ka, kb).
  near(x, y, z, r, g, b, kc, ka, kb, wc, wa, wb) {
    const { p, c, vp } = this;
    const w = vp[3] * x + vp[7] * y + vp[11] * z + vp[15];
    if (!(w > 0)) return false;
    const C = 3 * kc, A = 3 * ka, B = 3 * kb;
    const dx = x - (wc * p[C] + wa * p[A] + wb * p[B]);
    const dy = y - (wc * p[C + 1] + wa * p[A + 1] + wb * p[B + 1]);
    const dz = z - (wc * p[C + 2] + wa * p[A + 2] + wb * p[B + 2]);
    const lim = this.limit * w;
    if (dx * dx + dy * dy + dz * dz > lim * lim) return false;
    const ct = this.ctol;
    const Cc = 4 * kc, Ac = 4 * ka, Bc = 4 * kb;
    return (
      Math.abs(r - (wc * c[Cc] + wa * c[Ac] + wb * c[Bc])) <= ct &&
      Math.abs(g - (wc * c[Cc + 1] + wa * c[Ac + 1] + wb * c[Bc + 1])) <= ct &&
      Math.abs(b - (wc * c[Cc + 2] + wa * c[Ac + 2] + wb * c[Bc + 2])) <= ct
    );
  }

  // Whether a block of W x H cells drawn as two triangles, (p00, p01, p11)
  // and (p00, p11, p10), is within the tolerances at every particle in it
  // and, where W and H differ (a block cut by the grid), wherever its
  // diagonal crosses the full mesh's lines (only a square's diagonal runs
  // along its cells' diagonals).
  fits(i0, j0, W, H) {
    const { nx, p, c, vp, limit, ctol } = this;
    const k00 = j0 * nx + i0;
    const k10 = k00 + W;
    const k01 = k00 + H * nx;
    const k11 = k01 + W;
    const A = 3 * k00, B = 3 * k10, C = 3 * k01, D = 3 * k11;
    const E = 4 * k00, F = 4 * k10, G = 4 * k01, K = 4 * k11;
    // Corners p00, p10, p01, p11 and their colours. The loop below is
    // near() written out with these in locals: the hot loop of build(),
    // about twice as fast so on the hanging sheet (1.1 against 2.0 ms).
    const x00 = p[A], y00 = p[A + 1], z00 = p[A + 2];
    const x10 = p[B], y10 = p[B + 1], z10 = p[B + 2];
    const x01 = p[C], y01 = p[C + 1], z01 = p[C + 2];
    const x11 = p[D], y11 = p[D + 1], z11 = p[D + 2];
    const r00 = c[E], g00 = c[E + 1], b00 = c[E + 2];
    const r10 = c[F], g10 = c[F + 1], b10 = c[F + 2];
    const r01 = c[G], g01 = c[G + 1], b01 = c[G + 2];
    const r11 = c[K], g11 = c[K + 1], b11 = c[K + 2];
    const v3 = vp[3], v7 = vp[7], v11 = vp[11], v15 = vp[15];
    for (let v = 0; v <= H; v++) {
      for (let u = 0; u <= W; u++) {
        const k = (j0 + v) * nx + i0 + u;
        const a = 3 * k;
        const q = 4 * k;
        // Weights of p00, the off-diagonal corner (p01 on the side of the
        // diagonal where v / H >= u / W, else p10) and p11.
        const s = u / W;
        const t = v / H;
        const lower = t >= s;
        const w0 = 1 - (lower ? t : s);
        const w1 = lower ? t - s : s - t;
        const w2 = lower ? s : t;
        const x = p[a], y = p[a + 1], z = p[a + 2];
        const w = v3 * x + v7 * y + v11 * z + v15;
        if (!(w > 0)) return false;
        const dx = x - (w0 * x00 + w1 * (lower ? x01 : x10) + w2 * x11);
        const dy = y - (w0 * y00 + w1 * (lower ? y01 : y10) + w2 * y11);
        const dz = z - (w0 * z00 + w1 * (lower ? z01 : z10) + w2 * z11);
        const lim = limit * w;
        if (dx * dx + dy * dy + dz * dz > lim * lim) return false;
        if (Math.abs(c[q] - (w0 * r00 + w1 * (lower ? r01 : r10) + w2 * r11)) > ctol) return false;
        if (Math.abs(c[q + 1] - (w0 * g00 + w1 * (lower ? g01 : g10) + w2 * g11)) > ctol) return false;
        if (Math.abs(c[q + 2] - (w0 * b00 + w1 * (lower ? b01 : b10) + w2 * b11)) > ctol) return false;
      }
    }
    if (W === H) return true;
    // The diagonal, at fraction f from p00, meets the grid's columns at
    // f = a / W, its rows at f = b / H, and the cells' diagonals
    // (i - j = d) at f = d / (W - H).
    const cross = (f) => this.fullNear(i0 + f * W, j0 + f * H, k00, k11, f);
    for (let a = 1; a < W; a++) if (!cross(a / W)) return false;
    for (let b = 1; b < H; b++) if (!cross(b / H)) return false;
    const span = Math.abs(W - H);
    for (let d = 1; d < span; d++) if (!cross(d / span)) return false;
    return true;
  }

  // Whether the full mesh at grid point (gx, gy) is within the tolerances of
  // the point at fraction f along the segment from particle k0 to k1.
  fullNear(gx, gy, k0, k1, f) {
    const { nx, p, c } = this;
    // The full mesh's cell and its triangle there, split along p00-p11.
    const i = Math.min(Math.floor(gx), this.cx - 1);
    const j = Math.min(Math.floor(gy), this.cy - 1);
    const fx = gx - i;
    const fy = gy - j;
    const k00 = j * nx + i;
    const lower = fy >= fx;
    const kb = lower ? k00 + nx : k00 + 1;
    const w0 = 1 - (lower ? fy : fx);
    const w1 = lower ? fy - fx : fx - fy;
    const w2 = lower ? fx : fy;
    const A = 3 * k00, B = 3 * kb, C = 3 * (k00 + nx + 1);
    const E = 4 * k00, F = 4 * kb, G = 4 * (k00 + nx + 1);
    const x = w0 * p[A] + w1 * p[B] + w2 * p[C];
    const y = w0 * p[A + 1] + w1 * p[B + 1] + w2 * p[C + 1];
    const z = w0 * p[A + 2] + w1 * p[B + 2] + w2 * p[C + 2];
    const r = w0 * c[E] + w1 * c[F] + w2 * c[G];
    const g = w0 * c[E + 1] + w1 * c[F + 1] + w2 * c[G + 1];
    const b = w0 * c[E + 2] + w1 * c[F + 2] + w2 * c[G + 2];
    return this.near(x, y, z, r, g, b, k0, k1, k1, 1 - f, f, 0);
  }

  // The simplified surface of a fan at block point (u, v) (a particle or a
  // cell's centre) against the full mesh's point there.
  fanNear(i0, j0, S, m, u, v, x, y, z, r, g, b) {
    const nx = this.nx;
    const h = S >> 1;
    const du = u - h;
    const dv = v - h;
    const k0 = j0 * nx + i0;
    // The side of the square the ray from the centre through (u, v) meets,
    // and on it the segment between ring points (a, b) in block coordinates.
    let ai, aj, bi, bj;
    // The half of a split side the point is on: its first or second.
    if (dv <= -Math.abs(du)) {
      // Bottom, j = 0, running i = 0 to S.
      aj = bj = 0;
      ai = m & 1 && du > 0 ? h : 0;
      bi = m & 1 && du <= 0 ? h : S;
    } else if (du >= Math.abs(dv)) {
      // Right, i = S.
      ai = bi = S;
      aj = m & 2 && dv > 0 ? h : 0;
      bj = m & 2 && dv <= 0 ? h : S;
    } else if (dv >= Math.abs(du)) {
      // Top, j = S.
      aj = bj = S;
      ai = m & 4 && du > 0 ? h : 0;
      bi = m & 4 && du <= 0 ? h : S;
    } else {
      // Left, i = 0.
      ai = bi = 0;
      aj = m & 8 && dv > 0 ? h : 0;
      bj = m & 8 && dv <= 0 ? h : S;
    }
    // Barycentric weights of (u, v) in (centre, a, b).
    const ax = ai - h, ay = aj - h, bx = bi - h, by = bj - h;
    const det = ax * by - bx * ay;
    const wa = (du * by - bx * dv) / det;
    const wb = (ax * dv - du * ay) / det;
    return this.near(x, y, z, r, g, b, k0 + h * nx + h, k0 + aj * nx + ai, k0 + bj * nx + bi, 1 - wa - wb, wa, wb);
  }

  // Whether a fan is within the tolerances at every particle of its block
  // and at the centres of the cells on its anti-diagonal.
  fanFits(i0, j0, S, m) {
    const { nx, p, c } = this;
    for (let v = 0; v <= S; v++) {
      for (let u = 0; u <= S; u++) {
        const k = (j0 + v) * nx + i0 + u;
        const a = 3 * k;
        const q = 4 * k;
        if (!this.fanNear(i0, j0, S, m, u, v, p[a], p[a + 1], p[a + 2], c[q], c[q + 1], c[q + 2])) return false;
      }
    }
    return this.fanCentres(i0, j0, S, m);
  }

  // The centres of a fan's anti-diagonal cells (u + v = S - 1): the fan's
  // edges from the centre to p10 and p01 cross those cells against their
  // own diagonal, through their centres; every other edge runs along the
  // full mesh's lines. A cell's centre is the middle of its p00-p11
  // diagonal.
  fanCentres(i0, j0, S, m) {
    const { nx, p, c } = this;
    for (let u = 0; u < S; u++) {
      const v = S - 1 - u;
      const k = (j0 + v) * nx + i0 + u;
      const a = 3 * k;
      const q = 4 * k;
      const e = a + 3 * (nx + 1);
      const f = q + 4 * (nx + 1);
      const ok = this.fanNear(
        i0, j0, S, m, u + 0.5, v + 0.5,
        0.5 * (p[a] + p[e]), 0.5 * (p[a + 1] + p[e + 1]), 0.5 * (p[a + 2] + p[e + 2]),
        0.5 * (c[q] + c[f]), 0.5 * (c[q + 1] + c[f + 1]), 0.5 * (c[q + 2] + c[f + 2]),
      );
      if (!ok) return false;
    }
    return true;
  }

  // The live leaves' triangles into this.indices.
  emit() {
    const nx = this.nx;
    const out = this.indices;
    const ring = this.ring;
    let n = 0;
    for (let id = 0; id < this.leaves; id++) {
      if (!this.leafLive[id]) continue;
      const i0 = this.leafI[id];
      const j0 = this.leafJ[id];
      const L = this.leafL[id];
      const S = 1 << L;
      const m = L > 0 ? this.splitEdges(i0, j0, L) : 0;
      if (m) {
        const kc = (j0 + (S >> 1)) * nx + i0 + (S >> 1);
        const r = this.fanRing(i0, j0, S, m);
        for (let t = 0; t < r; t++) {
          out[n++] = kc;
          out[n++] = ring[t];
          out[n++] = ring[(t + 1) % r];
        }
        continue;
      }
      const W = Math.min(S, this.cx - i0);
      const H = Math.min(S, this.cy - j0);
      const k00 = j0 * nx + i0;
      const k10 = k00 + W;
      const k01 = k00 + H * nx;
      const k11 = k01 + W;
      out[n++] = k00;
      out[n++] = k01;
      out[n++] = k11;
      out[n++] = k00;
      out[n++] = k11;
      out[n++] = k10;
    }
    this.count = n;
  }
}
