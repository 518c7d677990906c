// The charts' point reduction (static/charts.js, columnPoints), checked in
// node: per pixel column it keeps the first, lowest, highest and last
// points, so the line drawn spans the same pixels as the full one.
//
//   node --test tests/e2e/charts.test.mjs

import { test } from "node:test";
import assert from "node:assert/strict";
import { columnPoints } from "../../static/charts.js";

// A random walk of n points across `width` pixels (deterministic).
function walk(n, width, seed = 7) {
  let s = seed;
  const rnd = () => ((s = (s * 1103515245 + 12345) % 2147483648) / 2147483648);
  const x = [];
  const y = [];
  let v = 50;
  for (let p = 0; p < n; p++) {
    x.push((p / (n - 1)) * (width - 0.001));
    v += rnd() - 0.5;
    y.push(v);
  }
  return { x, y };
}

test("each column keeps its first, last, lowest and highest point, in order, and no more", () => {
  for (const [n, width] of [[6000, 500], [1500, 700], [40, 500], [2, 10]]) {
    const { x, y } = walk(n, width);
    const kept = columnPoints(n, (p) => x[p], (p) => y[p]);
    for (let k = 1; k < kept.length; k++) assert.ok(kept[k] > kept[k - 1], "indices in order, each once");
    const cols = new Map();
    for (let p = 0; p < n; p++) {
      const c = Math.floor(x[p]);
      if (!cols.has(c)) cols.set(c, []);
      cols.get(c).push(p);
    }
    const keptSet = new Set(kept);
    for (const [c, ps] of cols) {
      const ys = ps.map((p) => y[p]);
      const mine = kept.filter((p) => Math.floor(x[p]) === c);
      assert.ok(keptSet.has(ps[0]) && keptSet.has(ps[ps.length - 1]), `column ${c}: first and last kept`);
      assert.equal(Math.min(...mine.map((p) => y[p])), Math.min(...ys), `column ${c}: lowest kept`);
      assert.equal(Math.max(...mine.map((p) => y[p])), Math.max(...ys), `column ${c}: highest kept`);
      assert.ok(mine.length <= 4);
    }
    assert.ok(kept.length <= 4 * cols.size);
    if (n > 8 * width) assert.ok(kept.length < n / 2, `${n} points over ${width} px: ${kept.length} kept`);
  }
});

test("points without a finite value are left out", () => {
  const y = [1, NaN, 3, Infinity, 2, 5];
  const x = [0, 0.2, 1.1, 1.5, 2.2, 2.7];
  const kept = columnPoints(6, (p) => x[p], (p) => y[p]);
  assert.deepEqual(kept, [0, 2, 4, 5]);
});
