// Canvas sizing shared by the 3D view and the charts.

// The drawing-buffer size, in device pixels, for a canvas of w x h CSS
// pixels on screen.
export function deviceSize(w, h) {
  const dpr = window.devicePixelRatio || 1;
  return [Math.max(1, Math.round(w * dpr)), Math.max(1, Math.round(h * dpr))];
}

// Match the canvas's drawing buffer to its size on screen; true if it
// changed.
export function fitCanvas(c) {
  const [w, h] = deviceSize(c.clientWidth, c.clientHeight);
  if (c.width === w && c.height === h) return false;
  c.width = w;
  c.height = h;
  return true;
}
