// The viewer draws a triangle mesh (a built-in shape), pins a vertex where
// it is clicked and drags another with Ctrl held, against the built
// server in headless Debian chromium.
//
//   (cd tests/e2e && npm ci) && TELAR_BIN=target/debug/telar node --test tests/e2e/mesh.test.mjs

import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import { mkdirSync } from "node:fs";
import { join, resolve, dirname } from "node:path";
import { fileURLToPath } from "node:url";
import { startServer, launchChromium, pixelStats } from "./harness.mjs";

const here = dirname(fileURLToPath(import.meta.url));
const root = resolve(here, "../..");
const bin = resolve(root, process.env.TELAR_BIN || "target/debug/telar");
const shots = join(here, "screenshots");
mkdirSync(shots, { recursive: true });

let server, base, chromiumHandle;

async function rest(path, opts) {
  return (await fetch(base + path, opts)).json();
}

async function until(what, fn, timeout = 15000) {
  const end = Date.now() + timeout;
  let last;
  while (Date.now() < end) {
    last = await fn();
    if (last) return last;
    await new Promise((r) => setTimeout(r, 100));
  }
  throw new Error(`timed out waiting for ${what} (last: ${JSON.stringify(last)})`);
}

before(async () => {
  server = await startServer(bin);
  base = server.base;
  chromiumHandle = await launchChromium();
});

after(async () => {
  if (chromiumHandle) await chromiumHandle.close();
  if (server) server.stop();
});

test("viewer: a built-in mesh is drawn, pinned by a click and dragged", async () => {
  const problems = [];
  const page = await chromiumHandle.browser.newPage();
  await page.setViewportSize({ width: 1200, height: 800 });
  page.on("console", (m) => m.type() === "error" && problems.push(m.text()));
  page.on("pageerror", (e) => problems.push(e.message));
  await page.goto(base + "/");
  await page.selectOption("#preset", "mesh-rectangle");
  await page.click("#create");
  await page.waitForFunction(() => window.telar.sessionId && window.telar.framesDrawn > 3, null, { timeout: 15000 });
  const id = await page.evaluate(() => window.telar.sessionId);

  // The mesh's own triangles (a 21 x 21 rectangle: 800) and its edges.
  const hello = await page.evaluate(() => window.telar.hello);
  assert.equal(hello.grid.ny, 1);
  assert.equal(hello.particles, 441);
  assert.equal(hello.triangles.length, 3 * 800);
  assert.ok(Math.abs(hello.extent - 1.0) < 1e-9, `extent ${hello.extent}`);
  const png = await page.locator("#gl").screenshot({ path: join(shots, "mesh-drawn.png") });
  const lit = await pixelStats(page, png);
  assert.ok(lit.lit > 0.02 * lit.total, `the canvas is almost blank (${lit.lit} of ${lit.total})`);

  // Click a vertex of the bottom row (20 rows below the pinned top): pinned.
  await page.waitForTimeout(500);
  const pinK = 20 * 21 + 4;
  const at = await page.evaluate((k) => window.telar.screenOf(k), pinK);
  await page.mouse.click(at[0], at[1]);
  const picked = await page.evaluate(() => window.telar.lastClickPick);
  assert.ok(picked >= 0, "the click picked no vertex");
  await until("the pin on the server", async () => (await rest(`/api/v1/sessions/${id}`)).pinned.includes(picked));
  // The controls' list names a mesh's vertex by its number, not as (i, j).
  const acks = await page.locator("#acks").innerText();
  assert.match(acks, new RegExp(`pin vertex ${picked}\\b`), `the controls' list says: ${acks}`);

  // Ctrl-drag the bottom right corner 100 px right and 80 px up.
  const dragK = 20 * 21 + 20;
  const start = (await rest(`/api/v1/sessions/${id}/frame`)).positions;
  const from = await page.evaluate((k) => window.telar.screenOf(k), dragK);
  await page.keyboard.down("Control");
  await page.mouse.move(from[0], from[1]);
  await page.mouse.down();
  for (let s = 1; s <= 10; s++) {
    await page.mouse.move(from[0] + 10 * s, from[1] - 8 * s);
    await page.waitForTimeout(30);
  }
  await page.waitForTimeout(200);
  const target = await page.evaluate(() => window.telar.lastDragTarget);
  // The vertex under the mouse when it was pressed (the cloth swings): one
  // of the bottom row's.
  assert.ok(target.index >= 20 * 21, `the drag took vertex ${target.index}, not one of the bottom row`);
  const before = start[target.index];
  const held = await until("the dragged vertex near its target", async () => {
    const p = (await rest(`/api/v1/sessions/${id}/frame`)).positions[target.index];
    const d = Math.hypot(p[0] - target.target[0], p[1] - target.target[1], p[2] - target.target[2]);
    return d < 0.15 ? p : null;
  });
  await page.locator("#gl").screenshot({ path: join(shots, "mesh-drag.png") });
  await page.mouse.up();
  await page.keyboard.up("Control");
  const moved = Math.hypot(held[0] - before[0], held[1] - before[1], held[2] - before[2]);
  assert.ok(moved > 0.1, `the dragged vertex moved only ${moved} m`);
  assert.deepEqual(problems, []);
  await page.close();
});
