// The part of the view that the cloth's WebGL canvas covers, and the
// projection that draws into it: plain geometry on arrays and rectangles,
// no WebGL and no DOM (gl.js uses it; tests/e2e/region.test.mjs checks it
// in node).

// The canvas is drawn upside down and shown flipped back by CSS. WebGL's
// rows run bottom to top, so a compositor shows a WebGL canvas flipped. In
// software compositing (no GPU) a flipped copy cannot be a plain row copy:
// it goes through the general resampling path, which measured 1.5-2 ms a
// picture at 1024 x 768 against 0.3-0.4 ms for the plain copy that the
// double flip allows (docs/viewer.md, "Drawing rate"). Drawn upside down, the
// CSS flip cancels the compositor's, and the picture is the same.
// `vp` (column major) seen through the flip: clip-space y negated.
export function flipY(vp) {
  const out = Float32Array.from(vp);
  for (let c = 0; c < 4; c++) out[4 * c + 1] = -out[4 * c + 1];
  return out;
}

// The view is W x H pixels, but its canvas covers only the part of it that
// a picture can change: where the cloth and its markers are, on a
// background of the clear colour (the view element's own, in CSS). In
// software WebGL every pixel of the canvas costs in every picture whatever
// it shows: the clear, the read back into the page (3 MB at 1024 x 768),
// and the compositor's copy. A hanging sheet covers about a quarter of the
// view.
//
// The canvas is sized in steps of REGION_STEP pixels, with a step to spare
// (half each way), and keeps its size while what is drawn fits in it and
// is not REGION_SLACK steps smaller: resizing it reallocates its buffers,
// moving it costs nothing.
export const REGION_STEP = 32;
const REGION_SLACK = 4;

// The rectangle {x, y, w, h} of a W x H view (pixels, from the top left),
// that holds particles 0..n-1 of `positions` seen through `vp`, `margin`
// pixels around them; near `current` (the last one), as above. The whole
// view when a particle is at or behind the eye, or not finite.
export function drawnRegion(positions, n, vp, W, H, margin, current) {
  let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
  for (let k = 0, a = 0; k < n; k++, a += 3) {
    const x = positions[a], y = positions[a + 1], z = positions[a + 2];
    const cw = vp[3] * x + vp[7] * y + vp[11] * z + vp[15];
    if (!(cw > 0)) return { x: 0, y: 0, w: W, h: H };
    const px = (vp[0] * x + vp[4] * y + vp[8] * z + vp[12]) / cw;
    const py = (vp[1] * x + vp[5] * y + vp[9] * z + vp[13]) / cw;
    if (px < x0) x0 = px;
    if (px > x1) x1 = px;
    if (py < y0) y0 = py;
    if (py > y1) y1 = py;
  }
  if (!(x1 >= x0 && y1 >= y0)) return { x: 0, y: 0, w: W, h: H };
  // NDC to pixels from the top left; y turns over.
  const G = REGION_STEP;
  const clamp = (v, lo, hi) => Math.max(lo, Math.min(hi, v));
  const left = clamp(Math.floor((((x0 + 1) / 2) * W - margin) / G) * G, 0, W);
  const right = clamp(Math.ceil((((x1 + 1) / 2) * W + margin) / G) * G, 0, W);
  const top = clamp(Math.floor((((1 - y1) / 2) * H - margin) / G) * G, 0, H);
  const bottom = clamp(Math.ceil((((1 - y0) / 2) * H + margin) / G) * G, 0, H);
  const needW = right - left;
  const needH = bottom - top;
  if (needW <= 0 || needH <= 0) return { x: 0, y: 0, w: Math.min(W, G), h: Math.min(H, G) };
  const keep = (have, need, all) => have >= need && have <= Math.min(all, need + REGION_SLACK * G);
  let w, h;
  if (current && current.w <= W && current.h <= H && keep(current.w, needW, W) && keep(current.h, needH, H)) {
    w = current.w;
    h = current.h;
  } else {
    w = Math.min(W, needW + G);
    h = Math.min(H, needH + G);
  }
  const x = clamp(left - Math.floor((w - needW) / 2), 0, W - w);
  const y = clamp(top - Math.floor((h - needH) / 2), 0, H - h);
  return { x, y, w, h };
}

// `vp` for a canvas that covers pixels [r.x, r.x + r.w) x [r.y, r.y + r.h)
// of a W x H view: the same pixels as the whole view's, in clip space
// scaled and shifted to the rectangle.
export function regionView(vp, r, W, H) {
  const a = W / r.w, bx = (W - 2 * r.x) / r.w - 1;
  const c = H / r.h, by = 1 - H / r.h + (2 * r.y) / r.h;
  const out = Float32Array.from(vp);
  for (let col = 0; col < 4; col++) {
    const wc = vp[4 * col + 3];
    out[4 * col] = a * vp[4 * col] + bx * wc;
    out[4 * col + 1] = c * vp[4 * col + 1] + by * wc;
  }
  return out;
}
