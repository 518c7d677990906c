// Canvas sizing shared by the 3D view and the charts.

// Match the canvas's drawing buffer to its size on screen (in device
// pixels); true if it changed.
export function fitCanvas(c) {
  const dpr = window.devicePixelRatio || 1;
  const w = Math.max(1, Math.round(c.clientWidth * dpr));
  const h = Math.max(1, Math.round(c.clientHeight * dpr));
  if (c.width === w && c.height === h) return false;
  c.width = w;
  c.height = h;
  return true;
}
