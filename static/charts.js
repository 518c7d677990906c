// Live line charts over simulated time (Canvas 2D).

import { fitCanvas } from "./canvas.js";

export class Chart {
  // series: [{key, label, color}]
  constructor(canvas, title, unit, series, maxPoints = 1500) {
    this.canvas = canvas;
    this.title = title;
    this.unit = unit;
    this.series = series;
    this.maxPoints = maxPoints;
    this.clear();
  }

  clear() {
    this.t = [];
    this.v = this.series.map(() => []);
    this.dirty = true;
  }

  push(time, values) {
    if (this.t.length && time < this.t[this.t.length - 1]) this.clear(); // a reset
    this.t.push(time);
    values.forEach((x, s) => this.v[s].push(x));
    if (this.t.length > this.maxPoints) {
      // Keep every other point of the older half: long runs stay cheap.
      const half = Math.floor(this.t.length / 2);
      const thin = (a) => a.filter((_, k) => k >= half || k % 2 === 0);
      this.t = thin(this.t);
      this.v = this.v.map(thin);
    }
    this.dirty = true;
  }

  draw() {
    if (!this.dirty) return;
    this.dirty = false;
    const c = this.canvas;
    fitCanvas(c);
    const dpr = window.devicePixelRatio || 1;
    const g = c.getContext("2d");
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    const w = c.clientWidth, h = c.clientHeight;
    g.clearRect(0, 0, w, h);
    g.font = "11px system-ui, sans-serif";
    g.fillStyle = "#ccc";
    g.fillText(`${this.title} (${this.unit})`, 58, 12);
    const L = 58, R = 8, T = 18, B = 18;
    const n = this.t.length;
    if (n < 2) {
      g.fillText("waiting for frames…", L, h / 2);
      return;
    }
    let lo = Infinity, hi = -Infinity;
    for (const a of this.v) for (const x of a) if (Number.isFinite(x)) { lo = Math.min(lo, x); hi = Math.max(hi, x); }
    if (!Number.isFinite(lo)) return;
    if (hi - lo < 1e-12 * Math.max(1, Math.abs(hi))) { hi += 0.5 * Math.max(1e-9, Math.abs(hi)); lo -= 0.5 * Math.max(1e-9, Math.abs(lo)); }
    const t0 = this.t[0], t1 = this.t[n - 1];
    const X = (t) => L + ((t - t0) / (t1 - t0 || 1)) * (w - L - R);
    const Y = (v) => T + (1 - (v - lo) / (hi - lo)) * (h - T - B);
    g.strokeStyle = "#444";
    g.lineWidth = 1;
    g.beginPath();
    for (const v of [lo, (lo + hi) / 2, hi]) {
      g.moveTo(L, Y(v));
      g.lineTo(w - R, Y(v));
      g.fillText(fmt(v), 2, Y(v) + 4);
    }
    g.stroke();
    g.fillText(`${t0.toFixed(2)} s`, L, h - 4);
    const end = `${t1.toFixed(2)} s`;
    g.fillText(end, w - R - g.measureText(end).width, h - 4);
    this.series.forEach((s, k) => {
      const a = this.v[k];
      g.strokeStyle = s.color;
      g.lineWidth = 1.5;
      g.beginPath();
      let started = false;
      for (const p of columnPoints(n, (p) => X(this.t[p]), (p) => Y(a[p]))) {
        const x = X(this.t[p]), y = Y(a[p]);
        if (!started) g.moveTo(x, y);
        else g.lineTo(x, y);
        started = true;
      }
      g.stroke();
    });
    let x = L + g.measureText(`${this.title} (${this.unit})`).width + 16;
    for (const s of this.series) {
      if (this.series.length < 2) break;
      g.fillStyle = s.color;
      g.fillRect(x, 5, 10, 8);
      g.fillStyle = "#ccc";
      g.fillText(s.label, x + 13, 12);
      x += g.measureText(s.label).width + 26;
    }
  }
}

// Of a line through points 0..n-1 at (x(p), y(p)) in pixels, x not
// decreasing: the indices worth drawing. In each pixel-wide column, the
// first, the lowest, the highest and the last point, in order; the line
// through them covers the same pixels as the line through all of them,
// and a chart of thousands of points costs a few per column (the M4
// aggregation of Jugel et al., VLDB 2014). Points with a
// non-finite y are left out.
export function columnPoints(n, x, y) {
  const out = [];
  let col = null;
  let first = -1, low = -1, high = -1, last = -1;
  let lowY = 0, highY = 0;
  const close = () => {
    if (first < 0) return;
    const keep = [first, low, high, last].sort((p, q) => p - q);
    for (let k = 0; k < keep.length; k++) if (k === 0 || keep[k] !== keep[k - 1]) out.push(keep[k]);
  };
  for (let p = 0; p < n; p++) {
    const v = y(p);
    if (!Number.isFinite(v)) continue;
    const c = Math.floor(x(p));
    if (c !== col) {
      close();
      col = c;
      first = low = high = last = p;
      lowY = highY = v;
      continue;
    }
    if (v < lowY) {
      low = p;
      lowY = v;
    }
    if (v > highY) {
      high = p;
      highY = v;
    }
    last = p;
  }
  close();
  return out;
}

export function fmt(v) {
  if (v === 0) return "0";
  const a = Math.abs(v);
  return a >= 1e4 || a < 1e-2 ? v.toExponential(2) : v.toPrecision(4);
}
