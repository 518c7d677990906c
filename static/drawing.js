// What the page draws, and when: the 3D view (render.js) at each display
// frame, the charts of the observables and the colour bar's range in a task
// of their own at most CHART_HZ times a second, and the rate of pictures.

import { afterFrame, coolWarm } from "./render.js";
import { Chart, fmt } from "./charts.js";

// The charts and the colour bar's label change at most CHART_HZ times a
// second: a redrawn chart is page area the compositor has to redraw, and at
// the cloth's 60 frames a second that competes with the 3D view. They are
// drawn in a task of their own, not in the display frame's callback, where
// a few milliseconds of path stroking in software would hold that frame up.
export const CHART_HZ = 10;

// Paint the cool-to-warm ramp into the colour bar's canvas.
function paintRamp(cb) {
  const g = cb.getContext("2d");
  for (let x = 0; x < cb.width; x++) {
    const [r, gg, b] = coolWarm(x / (cb.width - 1));
    g.fillStyle = `rgb(${r},${gg},${b})`;
    g.fillRect(x, 0, 1, cb.height);
  }
}

export class Drawing {
  // `view` a ClothView; `el` the page's elements: energy and separation
  // chart canvases, the colour bar's ramp canvas and its upper label.
  // `onDrawn()` is called after each picture of the view.
  constructor(view, el, onDrawn = () => {}) {
    this.view = view;
    this.cbHi = el.colorbarHigh;
    this.energy = new Chart(el.energy, "energy", "J", [
      { key: "kinetic", label: "kinetic", color: "#4fc3f7" },
      { key: "elastic", label: "elastic", color: "#ffb74d" },
      { key: "gravitational", label: "gravitational", color: "#81c784" },
      { key: "mechanical", label: "total", color: "#eeeeee" },
    ]);
    this.sep = new Chart(el.separation, "mean separation", "m", [{ key: "mean_separation", label: "mean separation", color: "#ce93d8" }]);
    paintRamp(el.colorbar);
    this.drawTimes = [];
    this.fps = 0;
    this.lastCharts = -Infinity;
    this.chartsDue = false;
    this.cbText = "";
    view.onDrawn = () => {
      this.drawTimes.push(performance.now());
      onDrawn();
    };
  }

  // An `observables` message from the stream.
  observe(m) {
    this.energy.push(m.time, [m.kinetic, m.elastic, m.gravitational, m.mechanical]);
    this.sep.push(m.time, [m.mean_separation]);
  }

  // A new session: empty charts.
  clear() {
    this.energy.clear();
    this.sep.clear();
  }

  start() {
    const loop = (now) => {
      this.tick(now);
      requestAnimationFrame(loop);
    };
    requestAnimationFrame(loop);
  }

  tick(now) {
    this.view.tick();
    const t = this.drawTimes;
    while (t.length && t[0] < now - 1000) t.shift();
    this.fps = t.length;
    if (now - this.lastCharts >= 1000 / CHART_HZ - 1 && !this.chartsDue) {
      this.lastCharts = now;
      this.chartsDue = true;
      afterFrame(() => this.drawCharts(), "user-visible");
    }
  }

  drawCharts() {
    this.chartsDue = false;
    this.energy.draw();
    this.sep.draw();
    const text = `${fmt(this.view.range[1])} J`;
    if (text !== this.cbText) this.cbHi.textContent = this.cbText = text;
  }
}
