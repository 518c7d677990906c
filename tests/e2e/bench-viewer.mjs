// The viewer's drawing rate, measured: frames drawn per second for the
// "large" preset (a 64 x 64 cloth streaming at 60 frames a second) on a
// 1024 x 768 canvas in headless Debian chromium with software WebGL.
//
//   cargo build --release
//   TELAR_BIN=target/release/telar node tests/e2e/bench-viewer.mjs [WINDOWS] [SECONDS] [BUSY]
//
// BUSY (default 0) threads spin for the whole run, each taking a core from
// the page and the server: a steady stand-in for a busier machine, so that
// two builds can be compared with less headroom than the machine has.
//
// It prints each window's figure (frames drawn and received per second, the
// share of pictures drawn with the simplified mesh and the triangles drawn
// a picture, and the CPU time all chromium processes spent per frame
// drawn), then the median; first as the viewer draws by default, then with
// the canvas over the whole view in every picture (rather than around the
// cloth), then that and "full mesh always" ticked (every triangle in every
// picture). On a small shared machine the windows differ
// a lot: the CPU per frame says more about the page's own cost than any
// single rate does. Not a test: it asserts nothing about speed and fails
// only when the page does (a console error, no frames).

import { readdirSync, readFileSync } from "node:fs";
import { Worker } from "node:worker_threads";
import { resolve, dirname } from "node:path";
import { fileURLToPath } from "node:url";
import { startServer, launchChromium, pixelStats } from "./harness.mjs";

const here = dirname(fileURLToPath(import.meta.url));
const root = resolve(here, "../..");
const bin = resolve(root, process.env.TELAR_BIN || "target/release/telar");
const windows = Number(process.argv[2] || 5);
const seconds = Number(process.argv[3] || 5);
const busy = Number(process.argv[4] || 0);

// CPU time (ms) used so far by every chromium process (Linux /proc).
function chromiumCpuMs() {
  const tick = 10; // USER_HZ = 100 on Linux
  let t = 0;
  for (const p of readdirSync("/proc")) {
    if (!/^\d+$/.test(p)) continue;
    try {
      if (!readFileSync(`/proc/${p}/cmdline`, "latin1").includes("chrom")) continue;
      const f = readFileSync(`/proc/${p}/stat`, "latin1").split(") ")[1].split(" ");
      t += (Number(f[11]) + Number(f[12])) * tick;
    } catch {
      // The process ended between the listing and the read.
    }
  }
  return t;
}

const server = await startServer(bin);
let chromium;
const spinners = [];
try {
  for (let k = 0; k < busy; k++) spinners.push(new Worker("for (;;);", { eval: true }));
  chromium = await launchChromium();
  const browser = chromium.browser;
  const page = await browser.newPage();
  const problems = [];
  page.on("console", (m) => m.type() === "error" && problems.push(m.text()));
  page.on("pageerror", (e) => problems.push(e.message));
  await page.setViewportSize({ width: 1400, height: 1000 });
  await page.goto(`${server.base}/`);
  await page.selectOption("#preset", "large");
  await page.click("#create");
  await page.waitForFunction(() => window.telar.framesDrawn > 3, null, { timeout: 20000 });
  await page.evaluate(() => window.telar.setCanvasSize(1024, 768));
  await page.waitForTimeout(3000);
  const size = await page.evaluate(() => {
    const v = document.getElementById("gl").getBoundingClientRect();
    const c = document.getElementById("gl-canvas");
    return [v.width, v.height, c.width, c.height];
  });
  const version = browser.browser()?.version() ?? "?";
  console.log(
    `viewer benchmark: preset large (64 x 64), view ${size[0]} x ${size[1]} (its canvas ${size[2]} x ${size[3]}, around the cloth), ` +
      `chromium ${version}, ${windows} windows of ${seconds} s` +
      (busy ? `, ${busy} other thread${busy > 1 ? "s" : ""} spinning` : ""),
  );
  const median = (xs) => xs.slice().sort((p, q) => p - q)[Math.floor(xs.length / 2)];
  const measure = async (label) => {
    const rates = [];
    const cpus = [];
    console.log(label);
    for (let w = 0; w < windows; w++) {
      const read = () =>
        page.evaluate(() => [window.telar.framesDrawn, window.telar.framesReceived, performance.now(), window.telar.view.simplifiedDrawn, window.telar.view.trianglesDrawn]);
      const a = await read();
      const c0 = chromiumCpuMs();
      await page.waitForTimeout(seconds * 1000);
      const b = await read();
      const c1 = chromiumCpuMs();
      const secs = (b[2] - a[2]) / 1000;
      const frames = b[0] - a[0];
      const drawn = frames / secs;
      const cpu = (c1 - c0) / Math.max(1, frames);
      const simplified = (100 * (b[3] - a[3])) / Math.max(1, frames);
      const triangles = (b[4] - a[4]) / Math.max(1, frames);
      rates.push(drawn);
      cpus.push(cpu);
      console.log(
        `  window ${w + 1}: ${drawn.toFixed(1)} frames drawn/s, ${((b[1] - a[1]) / secs).toFixed(1)} received/s, ` +
          `${simplified.toFixed(0)}% simplified, ${triangles.toFixed(0)} triangles a picture, ${cpu.toFixed(1)} ms chromium CPU per frame drawn`,
      );
    }
    console.log(
      `  median: ${median(rates).toFixed(1)} frames drawn/s (range ${Math.min(...rates).toFixed(1)}-${Math.max(...rates).toFixed(1)}), ` +
        `${median(cpus).toFixed(1)} ms chromium CPU per frame`,
    );
    return rates;
  };
  const auto = await measure(
    "as drawn by default (the canvas around the cloth; the mesh simplified where no particle moves by 0.5 px nor its colour by 2 levels):",
  );
  await page.evaluate(() => (window.telar.view.wholeCanvas = true));
  await page.waitForTimeout(1000);
  const whole = await measure("the canvas over the whole view (1024 x 768), the mesh simplified:");
  await page.check("#full-detail");
  await page.waitForTimeout(1000);
  const full = await measure("the canvas over the whole view, full mesh always:");
  // The share of the view the cloth covers: the cost of a picture grows with it.
  const png = await page.locator("#gl").screenshot();
  const { lit, total } = await pixelStats(page, png);
  console.log(`the cloth covers ${((100 * lit) / total).toFixed(0)}% of the view`);
  if (problems.length) throw new Error(`the page reported errors: ${problems.join("; ")}`);
  if (![...auto, ...whole, ...full].some((r) => r > 0)) throw new Error("no frames drawn");
} finally {
  for (const w of spinners) await w.terminate();
  if (chromium) await chromium.close();
  server.stop();
}
