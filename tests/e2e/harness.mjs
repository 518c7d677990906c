// What the end-to-end test and the viewer benchmark share: a telar server
// on a free loopback port, and Debian's chromium in headless mode with
// software WebGL and a fresh profile.

import { spawn } from "node:child_process";
import { mkdtempSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import net from "node:net";
import { chromium } from "playwright-core";

function freePort() {
  return new Promise((ok, fail) => {
    const s = net.createServer();
    s.listen(0, "127.0.0.1", () => {
      const { port } = s.address();
      s.close(() => ok(port));
    });
    s.on("error", fail);
  });
}

// `telar serve` from `bin` with a fresh data directory; resolves once it
// listens. Returns {base, stop}.
// `args`: more `telar serve` arguments; `prepare(dataDir)`: run before
// the server starts (making tokens, say), its result returned as `prepared`.
export async function startServer(bin, { args = [], prepare } = {}) {
  const port = await freePort();
  const dataDir = mkdtempSync(join(tmpdir(), "telar-e2e-data-"));
  const prepared = prepare ? prepare(dataDir) : undefined;
  const server = spawn(bin, ["serve", "--addr", `127.0.0.1:${port}`, "--data-dir", dataDir, ...args], {
    stdio: ["ignore", "ignore", "pipe"],
  });
  const stop = () => {
    server.kill("SIGTERM");
    rmSync(dataDir, { recursive: true, force: true });
  };
  // Not left running when this process ends some other way (an uncaught
  // error, a failed browser close).
  process.on("exit", () => server.kill("SIGTERM"));
  try {
    await new Promise((ok, fail) => {
      let err = "";
      const timer = setTimeout(() => fail(new Error(`server did not start: ${err}`)), 20000);
      server.stderr.on("data", (d) => {
        err += d;
        if (err.includes("telar: listening on")) {
          clearTimeout(timer);
          ok();
        }
      });
      server.on("exit", (code) => fail(new Error(`server exited (${code}): ${err}`)));
    });
  } catch (e) {
    stop();
    throw e;
  }
  return { base: `http://127.0.0.1:${port}`, stop, prepared };
}

// Headless chromium (CHROMIUM, else /usr/bin/chromium) with a fresh
// profile. Returns {browser (a BrowserContext), close}.
export async function launchChromium() {
  const profileDir = mkdtempSync(join(tmpdir(), "telar-e2e-profile-"));
  // playwright-core refuses --user-data-dir in args: a fresh profile
  // directory goes through launchPersistentContext instead.
  const browser = await chromium.launchPersistentContext(profileDir, {
    executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
    headless: true,
    args: [
      "--headless",
      "--no-sandbox",
      "--disable-gpu",
      "--disable-quic",
      "--no-first-run",
      "--disable-background-networking",
      "--disable-component-update",
      "--disable-sync",
      // WebGL without a GPU: ANGLE on SwiftShader (software).
      "--use-angle=swiftshader",
      "--enable-unsafe-swiftshader",
    ],
  });
  const close = async () => {
    await browser.close();
    rmSync(profileDir, { recursive: true, force: true });
  };
  return { browser, close };
}

// In the page: decode PNG screenshot `a64` (base64) and count its pixels
// that differ from the top-left one (the background) by more than `tol` in
// |dR| + |dG| + |dB|, those of them on its outline (a 4-neighbour is
// background), and a sample of every thousandth pixel; with a second
// screenshot `b64` of the same size, also how many pixels differ between
// the two.
async function analyse([a64, b64, tol]) {
  const decode = async (b64) => {
    const img = new Image();
    img.src = "data:image/png;base64," + b64;
    await img.decode();
    const c = new OffscreenCanvas(img.width, img.height);
    const g = c.getContext("2d");
    g.drawImage(img, 0, 0);
    return g.getImageData(0, 0, img.width, img.height);
  };
  const A = await decode(a64);
  const B = b64 ? await decode(b64) : null;
  if (B && (A.width !== B.width || A.height !== B.height)) throw new Error("screenshots of different sizes");
  const { width: w, height: h } = A;
  const a = A.data;
  const far = (x, y, k) => Math.abs(x[k] - y[k]) + Math.abs(x[k + 1] - y[k + 1]) + Math.abs(x[k + 2] - y[k + 2]);
  const lit = (k) => Math.abs(a[k] - a[0]) + Math.abs(a[k + 1] - a[1]) + Math.abs(a[k + 2] - a[2]) > tol;
  let differ = 0;
  let cloth = 0;
  let outline = 0;
  const sample = [];
  for (let y = 0; y < h; y++) {
    for (let x = 0; x < w; x++) {
      const k = 4 * (y * w + x);
      if (k % 4000 === 0) sample.push(a[k], a[k + 1], a[k + 2]);
      if (B && far(a, B.data, k) > tol) differ++;
      if (!lit(k)) continue;
      cloth++;
      const edge = (x > 0 && !lit(k - 4)) || (x + 1 < w && !lit(k + 4)) || (y > 0 && !lit(k - 4 * w)) || (y + 1 < h && !lit(k + 4 * w));
      if (edge) outline++;
    }
  }
  return { lit: cloth, outline, differ, total: w * h, sample };
}

// Of a PNG screenshot: how many pixels differ from the top-left one (the
// background), of how many, and a sample of every thousandth pixel for
// telling two pictures apart.
export function pixelStats(page, png, tol = 24) {
  return page.evaluate(analyse, [png.toString("base64"), null, tol]);
}

// Two PNG screenshots of the same size: how many pixels differ, how many
// differ from the background in the first (`lit`), and how many of those
// are on its outline.
export function pixelDiff(page, pngA, pngB, tol = 24) {
  return page.evaluate(analyse, [pngA.toString("base64"), pngB.toString("base64"), tol]);
}
