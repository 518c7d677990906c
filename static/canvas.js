// Canvas sizing shared by the 3D view and the charts.

// The drawing-buffer size, in device pixels, that matches the canvas's size
// on screen.
export function canvasSize(c) {
  const dpr = window.devicePixelRatio || 1;
  return [Math.max(1, Math.round(c.clientWidth * dpr)), Math.max(1, Math.round(c.clientHeight * dpr))];
}

// Match the canvas's drawing buffer to its size on screen; true if it
// changed.
export function fitCanvas(c) {
  const [w, h] = canvasSize(c);
  if (c.width === w && c.height === h) return false;
  c.width = w;
  c.height = h;
  return true;
}
