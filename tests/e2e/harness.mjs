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
export async function startServer(bin) {
  const port = await freePort();
  const dataDir = mkdtempSync(join(tmpdir(), "telar-e2e-data-"));
  const server = spawn(bin, ["serve", "--addr", `127.0.0.1:${port}`, "--data-dir", dataDir], {
    stdio: ["ignore", "ignore", "pipe"],
  });
  const stop = () => {
    server.kill("SIGTERM");
    rmSync(dataDir, { recursive: true, force: true });
  };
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
  return { base: `http://127.0.0.1:${port}`, stop };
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

// Of a PNG screenshot (decoded in `page`): how many pixels differ from the
// top-left one (the background), of how many, and a sample of every
// thousandth pixel for telling two pictures apart.
export function pixelStats(page, png) {
  return page.evaluate(async (b64) => {
    const img = new Image();
    img.src = "data:image/png;base64," + b64;
    await img.decode();
    const c = new OffscreenCanvas(img.width, img.height);
    const g = c.getContext("2d");
    g.drawImage(img, 0, 0);
    const d = g.getImageData(0, 0, img.width, img.height).data;
    const bg = [d[0], d[1], d[2]];
    let lit = 0;
    const sample = [];
    for (let k = 0; k < d.length; k += 4) {
      if (Math.abs(d[k] - bg[0]) + Math.abs(d[k + 1] - bg[1]) + Math.abs(d[k + 2] - bg[2]) > 24) lit++;
      if (k % 4000 === 0) sample.push(d[k], d[k + 1], d[k + 2]);
    }
    return { lit, total: d.length / 4, sample };
  }, png.toString("base64"));
}
