// The cloth's mesh, simplified where that changes the picture by less than
// the eye can see.
//
// A software rasteriser (SwiftShader, in a browser without a GPU) spends
// much of a dense cloth's drawing time per triangle rather than per pixel
// (README, "Drawing rate"). Most of a cloth is smooth at any one moment, and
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
// inside one of a block's two triangles (the block's diagonal runs along
// its cells' diagonals), and both surfaces are flat on each of them, so
// their distance is largest at a particle. The same holds for colour, which
// both interpolate linearly.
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
// mesh's diagonal, at the mean of its ends); a fan that fails is split too.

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
    // Each cell's leaf's level.
    this.cellLevel = new Int8Array(cells);
    // The leaves: corner cell, level, and whether still a leaf (a split
    // one is not). Each split adds at most four to at most 4/3 of the cells.
    const most = 2 * cells + 64;
    this.leafI = new Int32Array(most);
    this.leafJ = new Int32Array(most);
    this.leafL = new Int8Array(most);
    this.leafLive = new Uint8Array(most);
    this.leaves = 0;
    const Index = nx * ny <= 65536 ? Uint16Array : Uint32Array;
    // Never more than the full mesh: a fan has at most 8 triangles and
    // covers at least 4 cells (8 triangles of the full mesh).
    this.indices = new Index(6 * cells);
    this.count = 0;
    this.ring = new Int32Array(9);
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
    // Balance, then check the fans; a failed fan is split, which may
    // unbalance its neighbours: repeat until nothing changes.
    for (;;) {
      while (this.balance());
      if (!this.checkFans()) break;
    }
    this.emit();
    return this.indices.subarray(0, this.count);
  }

  // Leaves for the block of 2^L cells a side at cell (i0, j0), as large as
  // pass the test (a block reaching past the grid is split).
  visit(i0, j0, L) {
    if (i0 >= this.cx || j0 >= this.cy) return;
    const S = 1 << L;
    const inside = i0 + S <= this.cx && j0 + S <= this.cy;
    if (L === 0 || (inside && this.fits(i0, j0, S))) {
      this.addLeaf(i0, j0, L);
      return;
    }
    const h = S >> 1;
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
    const S = 1 << L;
    const cx = this.cx;
    const i1 = Math.min(i0 + S, cx);
    const j1 = Math.min(j0 + S, this.cy);
    for (let j = j0; j < j1; j++) this.cellLevel.fill(L, j * cx + i0, j * cx + i1);
  }

  // Replace a leaf by its four quarters, each tested again.
  split(id) {
    this.leafLive[id] = 0;
    const i0 = this.leafI[id];
    const j0 = this.leafJ[id];
    const L = this.leafL[id];
    const h = 1 << (L - 1);
    this.visit(i0, j0, L - 1);
    this.visit(i0 + h, j0, L - 1);
    this.visit(i0, j0 + h, L - 1);
    this.visit(i0 + h, j0 + h, L - 1);
  }

  // The smallest level among the cells across one edge of a block (127 at
  // the grid's border): side 0 below (j0 - 1), 1 right, 2 above, 3 left.
  across(i0, j0, S, side) {
    const { cx, cy, cellLevel } = this;
    let lo = 127;
    if (side === 0 || side === 2) {
      const j = side === 0 ? j0 - 1 : j0 + S;
      if (j < 0 || j >= cy) return lo;
      for (let i = i0, at = j * cx + i0; i < i0 + S; i++, at++) if (cellLevel[at] < lo) lo = cellLevel[at];
    } else {
      const i = side === 3 ? i0 - 1 : i0 + S;
      if (i < 0 || i >= cx) return lo;
      for (let j = j0, at = j0 * cx + i; j < j0 + S; j++, at += cx) if (cellLevel[at] < lo) lo = cellLevel[at];
    }
    return lo;
  }

  // One pass of splitting every leaf with a neighbour two or more levels
  // smaller; true if any was split.
  balance() {
    let changed = false;
    const n = this.leaves;
    for (let id = 0; id < n; id++) {
      const L = this.leafL[id];
      if (!this.leafLive[id] || L < 2) continue;
      const i0 = this.leafI[id];
      const j0 = this.leafJ[id];
      const S = 1 << L;
      for (let side = 0; side < 4; side++) {
        if (this.across(i0, j0, S, side) < L - 1) {
          this.split(id);
          changed = true;
          break;
        }
      }
    }
    return changed;
  }

  // Which edges of a leaf meet smaller leaves (bit `side` set, sides as in
  // across()); after balancing, each such edge's midpoint is their corner.
  splitEdges(i0, j0, L) {
    const S = 1 << L;
    let m = 0;
    for (let side = 0; side < 4; side++) if (this.across(i0, j0, S, side) < L) m |= 1 << side;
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

  // Check every fan; split those that fail. True if any was split.
  checkFans() {
    let changed = false;
    const n = this.leaves;
    for (let id = 0; id < n; id++) {
      const L = this.leafL[id];
      if (!this.leafLive[id] || L < 1) continue;
      const i0 = this.leafI[id];
      const j0 = this.leafJ[id];
      const m = this.splitEdges(i0, j0, L);
      if (m && !this.fanFits(i0, j0, 1 << L, m)) {
        this.split(id);
        changed = true;
      }
    }
    return changed;
  }

  // Whether the full mesh's point with position q (3 values at qa in qs,
  // scaled by qw: a particle, or the sum of a diagonal's two ends with qw =
  // 0.5) and colour is within the tolerances of the simplified surface at
  // weights (wc, wa, wb) of particles (kc, ka, kb).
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

  // Whether a block drawn as two triangles, (p00, p01, p11) and
  // (p00, p11, p10), is within the tolerances at every particle in it.
  fits(i0, j0, S) {
    const { nx, p, c, vp, limit, ctol } = this;
    const k00 = j0 * nx + i0;
    const [A, B, C, D] = [3 * k00, 3 * (k00 + S), 3 * (k00 + S * nx), 3 * (k00 + S * nx + S)];
    const [E, F, G, H] = [4 * k00, 4 * (k00 + S), 4 * (k00 + S * nx), 4 * (k00 + S * nx + S)];
    // Corners p00, p10, p01, p11 and their colours.
    const x00 = p[A], y00 = p[A + 1], z00 = p[A + 2];
    const x10 = p[B], y10 = p[B + 1], z10 = p[B + 2];
    const x01 = p[C], y01 = p[C + 1], z01 = p[C + 2];
    const x11 = p[D], y11 = p[D + 1], z11 = p[D + 2];
    const r00 = c[E], g00 = c[E + 1], b00 = c[E + 2];
    const r10 = c[F], g10 = c[F + 1], b10 = c[F + 2];
    const r01 = c[G], g01 = c[G + 1], b01 = c[G + 2];
    const r11 = c[H], g11 = c[H + 1], b11 = c[H + 2];
    const v3 = vp[3], v7 = vp[7], v11 = vp[11], v15 = vp[15];
    for (let v = 0; v <= S; v++) {
      for (let u = 0; u <= S; u++) {
        const k = (j0 + v) * nx + i0 + u;
        const a = 3 * k;
        const q = 4 * k;
        // Weights of p00, the off-diagonal corner (p01 where v >= u, else
        // p10) and p11.
        const lower = v >= u;
        const w0 = 1 - (lower ? v : u) / S;
        const w1 = (lower ? v - u : u - v) / S;
        const w2 = (lower ? u : v) / S;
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
    return true;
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
  // and at the centres of the cells on its anti-diagonal. The fan's edges
  // from the centre to p10 and p01 cross those cells against their own
  // diagonal, through their centres; every other edge runs along the full
  // mesh's lines.
  fanFits(i0, j0, S, m) {
    const { nx, p, c } = this;
    for (let v = 0; v <= S; v++) {
      for (let u = 0; u <= S; u++) {
        const k = (j0 + v) * nx + i0 + u;
        const a = 3 * k;
        const q = 4 * k;
        if (!this.fanNear(i0, j0, S, m, u, v, p[a], p[a + 1], p[a + 2], c[q], c[q + 1], c[q + 2])) return false;
        if (u + v !== S - 1) continue;
        // The centre of cell (u, v): the middle of its p00-p11 diagonal.
        const e = a + 3 * (nx + 1);
        const f = q + 4 * (nx + 1);
        const ok = this.fanNear(
          i0, j0, S, m, u + 0.5, v + 0.5,
          0.5 * (p[a] + p[e]), 0.5 * (p[a + 1] + p[e + 1]), 0.5 * (p[a + 2] + p[e + 2]),
          0.5 * (c[q] + c[f]), 0.5 * (c[q + 1] + c[f + 1]), 0.5 * (c[q + 2] + c[f + 2]),
        );
        if (!ok) return false;
      }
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
      const k00 = j0 * nx + i0;
      const k10 = k00 + S;
      const k01 = k00 + S * nx;
      const k11 = k01 + S;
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
