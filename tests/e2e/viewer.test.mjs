// End-to-end test of the browser viewer: the built server, Debian's
// chromium (headless, through playwright-core; no downloaded browser).
//
//   (cd tests/e2e && npm ci) && TELAR_BIN=target/debug/telar node --test tests/e2e/
//
// TELAR_BIN: the server binary (default target/debug/telar, from the
// repository root); CHROMIUM: the browser (default /usr/bin/chromium).

import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import { mkdirSync } from "node:fs";
import { join, resolve, dirname } from "node:path";
import { fileURLToPath } from "node:url";
import { startServer, launchChromium, pixelStats, pixelDiff } from "./harness.mjs";

const here = dirname(fileURLToPath(import.meta.url));
const root = resolve(here, "../..");
const bin = resolve(root, process.env.TELAR_BIN || "target/debug/telar");
const shots = join(here, "screenshots");
mkdirSync(shots, { recursive: true });

let server, base, browser, chromiumHandle; // browser: a BrowserContext

async function rest(path, opts) {
  const r = await fetch(base + path, opts);
  return r.json();
}

async function until(what, fn, timeout = 15000, every = 100) {
  const end = Date.now() + timeout;
  let last;
  while (Date.now() < end) {
    last = await fn();
    if (last) return last;
    await new Promise((r) => setTimeout(r, every));
  }
  throw new Error(`timed out waiting for ${what} (last: ${JSON.stringify(last)})`);
}

async function newPage(problems) {
  const page = await browser.newPage();
  await page.setViewportSize({ width: 1400, height: 900 });
  page.on("console", (m) => {
    if (m.type() === "error") problems.push(`console error: ${m.text()}`);
  });
  page.on("pageerror", (e) => problems.push(`page error: ${e.message}`));
  return page;
}

async function createFromPreset(page, preset) {
  await page.goto(base + "/");
  await page.selectOption("#preset", preset);
  await page.click("#create");
  await page.waitForFunction(() => window.telar.sessionId && window.telar.framesDrawn > 3, null, { timeout: 15000 });
  const id = await page.evaluate(() => window.telar.sessionId);
  assert.match(page.url(), new RegExp(`[?&]session=${id}`));
  return id;
}

// Pixels of the canvas that differ from the background, and a hash-like
// sample for comparing two frames.
async function canvasStats(page, file) {
  const png = await page.locator("#gl").screenshot({ path: join(shots, file) });
  return pixelStats(page, png);
}

before(async () => {
  server = await startServer(bin);
  base = server.base;
  chromiumHandle = await launchChromium();
  browser = chromiumHandle.browser;
});

after(async () => {
  if (chromiumHandle) await chromiumHandle.close();
  if (server) server.stop();
});

test("viewer: create, draw, wind, pin, drag", async () => {
  const problems = [];
  const page = await newPage(problems);
  const id = await createFromPreset(page, "two-corners");

  // The cloth is drawn, and it moves.
  await page.waitForTimeout(300);
  const a = await canvasStats(page, "frame-a.png");
  await page.waitForTimeout(400);
  const b = await canvasStats(page, "frame-b.png");
  assert.ok(a.lit > 0.02 * a.total, `the canvas is almost blank (${a.lit} of ${a.total} pixels lit)`);
  assert.notDeepEqual(a.sample, b.sample, "two frames 0.4 s apart look the same");

  // A wind change, acknowledged on the page.
  await page.fill("#wind-visc", "0.5");
  await page.locator("#wind-speed").fill("3");
  await page.click("#wind-apply");
  await page.waitForSelector('#acks li[data-op="wind"][data-state="applied"]', { timeout: 10000 });
  assert.equal(await page.evaluate(() => window.telar.lastAck && window.telar.lastAck.op), "wind");

  // Let the swing die down a little, then click the bottom middle particle
  // (7, 14) to pin it.
  await page.waitForTimeout(1000);
  const nx = 15;
  const pinK = 14 * nx + 7;
  const at = await page.evaluate((k) => window.telar.screenOf(k), pinK);
  await page.mouse.click(at[0], at[1]);
  // The particle nearest the click when it came (the cloth moves).
  const pinnedK = await page.evaluate(() => window.telar.lastClickPick);
  assert.ok(pinnedK >= 0, "the click picked no particle");
  await until("the pin on the server", async () => (await rest(`/api/v1/sessions/${id}`)).pinned.includes(pinnedK));
  await page.waitForFunction((k) => window.telar.pinned.includes(k), pinnedK);

  // Ctrl-drag the bottom left corner (0, 14) 120 px right and 80 px up.
  const dragK = 14 * nx;
  const before = (await rest(`/api/v1/sessions/${id}/frame`)).positions[dragK];
  const from = await page.evaluate((k) => window.telar.screenOf(k), dragK);
  await page.keyboard.down("Control");
  await page.mouse.move(from[0], from[1]);
  await page.mouse.down();
  for (let s = 1; s <= 10; s++) {
    await page.mouse.move(from[0] + 12 * s, from[1] - 8 * s);
    await page.waitForTimeout(30);
  }
  await page.waitForTimeout(200);
  const target = await page.evaluate(() => window.telar.lastDragTarget);
  assert.equal(target.index, dragK);
  const held = await until("the dragged particle near its target", async () => {
    const p = (await rest(`/api/v1/sessions/${id}/frame`)).positions[dragK];
    const d = Math.hypot(p[0] - target.target[0], p[1] - target.target[1], p[2] - target.target[2]);
    return d < 0.1 ? p : null;
  });
  await page.locator("#gl").screenshot({ path: join(shots, "viewer-drag.png") });
  await page.mouse.up();
  await page.keyboard.up("Control");
  const moved = Math.hypot(held[0] - before[0], held[1] - before[1], held[2] - before[2]);
  assert.ok(moved > 0.1, `the dragged particle moved only ${moved} m`);
  await page.waitForSelector('#acks li[data-op="release"][data-state="applied"]', { timeout: 10000 });

  // Keyboard: space pauses.
  await page.locator("#gl").focus();
  await page.keyboard.press(" ");
  await until("paused", async () => (await rest(`/api/v1/sessions/${id}`)).status === "paused");
  await page.waitForFunction(() => window.telar.status === "paused");
  await page.keyboard.press(" ");
  await until("running", async () => (await rest(`/api/v1/sessions/${id}`)).status === "running");

  await page.screenshot({ path: join(shots, "viewer.png") });
  assert.deepEqual(problems, []);
  await page.close();
});

test("viewer: fork here, and replay from the list of runs", async () => {
  const problems = [];
  const page = await newPage(problems);
  const id = await createFromPreset(page, "two-corners");
  await page.fill("#wind-visc", "0.5");
  await page.locator("#wind-speed").fill("4");
  await page.click("#wind-apply");
  await page.waitForSelector('#acks li[data-op="wind"][data-state="applied"]', { timeout: 10000 });
  await page.waitForTimeout(500);

  // Fork here: a new session from the frame on screen, joined and drawn.
  await page.click("#fork");
  const fork = await page.waitForFunction((old) => window.telar.sessionId !== old && window.telar.sessionId, id, { timeout: 10000 }).then((h) => h.jsonValue());
  const forked = await until("the fork's first frame checked", async () => {
    const s = await rest(`/api/v1/sessions/${fork}`);
    return s.replay && s.replay.checked === 1 ? s : null;
  });
  assert.equal(forked.fork_of.id, id);
  assert.equal(forked.replay.mismatched, 0, "the fork starts from the original's frame, bit for bit");
  const drawn = await page.evaluate(() => window.telar.framesDrawn);
  await page.waitForFunction((n) => window.telar.framesDrawn > n + 3, drawn, { timeout: 10000 });
  assert.equal(await page.locator("#err-fork").textContent(), "");

  // The runs list has both; Replay on the original joins its replay.
  await page.click("#runs-refresh");
  await page.waitForSelector(`#runs-list li[data-id="${fork}"]`, { timeout: 10000 });
  await page.click(`#runs-list li[data-id="${id}"] button.replay`);
  const replay = await page.waitForFunction((f) => window.telar.sessionId !== f && window.telar.sessionId, fork, { timeout: 10000 }).then((h) => h.jsonValue());
  const r = await rest(`/api/v1/sessions/${replay}`);
  assert.equal(r.replay_of, id);
  await until("the replay's frames checked", async () => {
    const s = await rest(`/api/v1/sessions/${replay}`);
    return s.replay.checked > 5 ? s : null;
  });
  const s = await rest(`/api/v1/sessions/${replay}`);
  assert.equal(s.replay.mismatched, 0, JSON.stringify(s.replay));
  await page.screenshot({ path: join(shots, "viewer-runs.png") });

  // Stopped, the original offers Restore: a new session from its last
  // checkpoint (written when it stopped), joined and drawn.
  await fetch(`${base}/api/v1/sessions/${id}`, { method: "DELETE" });
  await until("the original stopped in the catalogue", async () => (await rest(`/api/v1/runs/${id}`)).status === "stopped");
  await page.click("#runs-refresh");
  await page.waitForSelector(`#runs-list li[data-id="${id}"] button.restore`, { timeout: 10000 });
  assert.equal(await page.locator(`#runs-list li[data-id="${fork}"] button.restore`).count(), 0, "a live run has no Restore");
  await page.click(`#runs-list li[data-id="${id}"] button.restore`);
  const restored = await page.waitForFunction((r) => window.telar.sessionId !== r && window.telar.sessionId, replay, { timeout: 10000 }).then((h) => h.jsonValue());
  const back = await rest(`/api/v1/sessions/${restored}`);
  assert.equal(back.restore_of.id, id);
  assert.ok(back.restore_of.step > 0, JSON.stringify(back.restore_of));
  const before = await page.evaluate(() => window.telar.framesDrawn);
  await page.waitForFunction((n) => window.telar.framesDrawn > n + 3, before, { timeout: 10000 });
  assert.equal(await page.locator("#err-runs").textContent(), "");
  assert.deepEqual(problems, []);
  for (const sid of [fork, replay, restored]) await fetch(`${base}/api/v1/sessions/${sid}`, { method: "DELETE" });
  await page.close();
});

test("viewer: validation error beside its field; ?session= joins; reconnects; divergence shown", async () => {
  const problems = [];
  const page = await newPage(problems);
  await page.goto(base + "/");
  const spec = JSON.parse(await page.inputValue("#spec"));
  spec.grid.nx = 0;
  await page.fill("#spec", JSON.stringify(spec, null, 2));
  await page.click("#create");
  await page.waitForFunction(() => document.getElementById("err-spec").textContent.includes("spec.grid.nx"));
  const made = await rest("/api/v1/sessions", {
    method: "POST",
    headers: { "Content-Type": "application/json" },
    body: JSON.stringify({ spec: { ...spec, grid: { ...spec.grid, nx: 8 } }, mode: "realtime" }),
  });
  await page.goto(`${base}/?session=${made.id}`);
  await page.waitForFunction((id) => window.telar.sessionId === id && window.telar.framesDrawn > 2, made.id);
  // A dropped connection comes back by itself.
  const got = await page.evaluate(() => window.telar.framesReceived);
  await page.evaluate(() => window.telar.dropConnection());
  await page.waitForFunction(() => !window.telar.connected);
  await page.waitForFunction((n) => window.telar.connected && window.telar.framesReceived > n + 5, got, { timeout: 10000 });
  // Recreate at another speed: a new session with the same spec.
  await page.fill("#speed-new", "2");
  await page.click("#recreate");
  await page.waitForFunction((id) => window.telar.sessionId !== id && window.telar.framesDrawn > 2, made.id);
  const again = await page.evaluate(() => window.telar.sessionId);
  assert.equal((await rest(`/api/v1/sessions/${again}`)).speed, 2);
  assert.match(page.url(), new RegExp(`[?&]session=${again}`));
  // A diverged session says so, with the reason.
  const bad = await rest("/api/v1/sessions", {
    method: "POST",
    headers: { "Content-Type": "application/json" },
    body: JSON.stringify({
      spec: { ...spec, grid: { ...spec.grid, nx: 8 }, run: { ...spec.run, divergence_stretch: 1.01 } },
      mode: "realtime",
    }),
  });
  assert.ok(bad.id, JSON.stringify(bad));
  await page.goto(`${base}/?session=${bad.id}`);
  await page.waitForFunction(() => /DIVERGED.*stretched/.test(document.getElementById("banner").textContent), null, { timeout: 15000 });
  assert.match(await page.textContent("#status-line"), /diverged/);
  // 4xx answers show as console errors in chromium ("Failed to load
  // resource"): the one deliberate 422 above is expected.
  const rest_ = problems.filter((p) => !/status of 422/.test(p));
  assert.deepEqual(rest_, []);
  await page.close();
});

test("viewer: a torn cloth is redrawn with its cut", async () => {
  const problems = [];
  const page = await newPage(problems);
  // 8 x 8, flat, no gravity, left edge pinned; springs break at 30%.
  const n = 8;
  const spec = {
    version: 1,
    grid: { nx: n, ny: n, spacing: 0.1, orientation: "vertical" },
    springs: { topology: 8, stiffness: 1000 },
    gravity: [0, 0, 0],
    damping: 1,
    pins: { preset: "left_edge" },
    integrator: { method: "beeman", dt: 1e-3 },
    run: { duration: 100, record_interval: 0.01 },
    tearing: { strain: 0.3 },
  };
  const made = await rest("/api/v1/sessions", {
    method: "POST",
    headers: { "Content-Type": "application/json" },
    body: JSON.stringify({ spec, mode: "realtime" }),
  });
  assert.ok(made.id, JSON.stringify(made));
  await page.goto(`${base}/?session=${made.id}`);
  await page.waitForFunction((id) => window.telar.sessionId === id && window.telar.framesDrawn > 2, made.id);
  const whole = 2 * (n - 1) * (n - 1);
  await canvasStats(page, "tear-before.png");
  // Pull the right edge 1 m further right.
  for (let j = 0; j < n; j++) {
    await rest(`/api/v1/sessions/${made.id}/drag`, {
      method: "POST",
      headers: { "Content-Type": "application/json" },
      body: JSON.stringify({ i: n - 1, j, target: [0.1 * (n - 1) + 1.0, -0.1 * j, 0] }),
    });
  }
  await page.waitForFunction((w) => window.telar.drawnTriangles > 0 && window.telar.drawnTriangles < w, whole, { timeout: 15000 });
  await page.waitForTimeout(500);
  const after = await canvasStats(page, "tear-after.png");
  assert.ok(after.lit > 0, "the torn cloth is still drawn");
  const drawn = await page.evaluate(() => [window.telar.drawnTriangles, window.telar.brokenSprings]);
  console.log(`torn: ${drawn[0]} of ${whole} triangles drawn, ${drawn[1]} springs broken`);
  assert.ok(drawn[1] > 0);
  await fetch(`${base}/api/v1/sessions/${made.id}`, { method: "DELETE" });
  assert.deepEqual(problems, []);
  await page.close();
});

test("viewer: every preset is accepted and drawn", async () => {
  const { PRESETS } = await import(resolve(root, "static/presets.js"));
  const problems = [];
  const page = await newPage(problems);
  // A session is deleted only once the page has moved on to the next one:
  // the page polls its own session, and a 404 would log a console error.
  let previous = null;
  for (const p of PRESETS) {
    const id = await createFromPreset(page, p.id);
    if (previous) await fetch(`${base}/api/v1/sessions/${previous}`, { method: "DELETE" });
    previous = id;
    await page.waitForTimeout(700);
    const s = await rest(`/api/v1/sessions/${id}`);
    assert.equal(s.status, "running", `preset ${p.id}: ${s.status} ${s.reason}`);
    await page.locator("#gl").screenshot({ path: join(shots, `preset-${p.id}.png`) });
  }
  // The integrator menu: implicit Euler at 10 ms, a step the explicit
  // presets could not take, runs and streams.
  await page.selectOption("#preset", "two-corners");
  await page.selectOption("#integrator", "implicit_euler");
  assert.match(await page.inputValue("#spec"), /"method": "implicit_euler"/);
  await page.click("#create");
  // framesDrawn counts on from the last session: the new one's hello (join
  // clears the last) says the stream has begun.
  await page.waitForFunction((old) => window.telar.sessionId !== old && window.telar.hello && window.telar.framesDrawn > 3, previous, {
    timeout: 15000,
  });
  const id = await page.evaluate(() => window.telar.sessionId);
  await fetch(`${base}/api/v1/sessions/${previous}`, { method: "DELETE" });
  previous = id;
  const integrator = await page.evaluate(() => window.telar.hello.spec.integrator);
  assert.equal(integrator.method, "implicit_euler");
  assert.equal(integrator.dt, 0.01);
  const before = (await rest(`/api/v1/sessions/${id}`)).step;
  await page.waitForTimeout(700);
  const s = await rest(`/api/v1/sessions/${id}`);
  assert.equal(s.status, "running", `implicit Euler: ${s.status} ${s.reason}`);
  assert.ok(s.step > before, `implicit Euler steps: ${before} -> ${s.step}`);
  await page.close();
  if (previous) await fetch(`${base}/api/v1/sessions/${previous}`, { method: "DELETE" });
  assert.deepEqual(problems, []);
});

test("viewer: the spec's obstacles are drawn", async () => {
  const problems = [];
  const page = await newPage(problems);
  const id = await createFromPreset(page, "drape-sphere");
  assert.equal(await page.evaluate(() => window.telar.view.drawing.solids.length), 2);
  const withSolids = await canvasStats(page, "obstacles-on.png");
  // The same view with the obstacles left out: many fewer pixels drawn.
  await page.evaluate(() => {
    const d = window.telar.view.drawing;
    d.hidden = d.solids;
    d.solids = [];
    window.telar.view.dirty = true;
  });
  await page.waitForTimeout(200);
  const without = await canvasStats(page, "obstacles-off.png");
  assert.ok(withSolids.lit > without.lit + 2000, `obstacles drawn: ${withSolids.lit} vs ${without.lit} pixels`);
  await page.evaluate(() => {
    const d = window.telar.view.drawing;
    d.solids = d.hidden;
    window.telar.view.dirty = true;
  });
  // Frames carry their time, which places a moving obstacle.
  const t = await page.evaluate(() => window.telar.view.time);
  assert.ok(t > 0, `frames carry their time: ${t}`);
  await page.close();
  await fetch(`${base}/api/v1/sessions/${id}`, { method: "DELETE" });
  assert.deepEqual(problems, []);
});

// The large preset in a 1024 x 768 view, paused: pictures of one frame.
async function pausedLargeSheet(problems) {
  const page = await newPage(problems);
  await page.setViewportSize({ width: 1400, height: 1000 });
  const id = await createFromPreset(page, "large");
  await page.evaluate(() => window.telar.setCanvasSize(1024, 768));
  await page.waitForTimeout(1500);
  await page.click("#pause");
  await until("paused", () => page.evaluate(() => window.telar.status === "paused"));
  await page.waitForTimeout(300);
  return { page, id };
}

// A new picture of the paused frame, on screen: its screenshot, whether it
// was simplified, its triangles and the canvas's size.
async function redrawn(page, file) {
  const n = await page.evaluate(() => {
    window.telar.view.dirty = true;
    return window.telar.framesDrawn;
  });
  await page.waitForFunction((n) => window.telar.framesDrawn > n, n);
  // Drawn just after a display frame, shown at the next one.
  await page.evaluate(() => new Promise((ok) => requestAnimationFrame(() => requestAnimationFrame(ok))));
  const [simplified, triangles, canvas] = await page.evaluate(() => {
    const d = window.telar.view.drawing;
    const c = document.getElementById("gl-canvas");
    return [d.simplified, d.trianglesDrawn, [c.width, c.height]];
  });
  return { simplified, triangles, canvas, png: await page.locator("#gl").screenshot({ path: join(shots, file) }) };
}

test("viewer: the simplified mesh draws the full mesh's picture but for its outline", async () => {
  const problems = [];
  const { page, id } = await pausedLargeSheet(problems);
  await page.setChecked("#full-detail", false);
  const simple = await redrawn(page, "lod-simplified.png");
  await page.setChecked("#full-detail", true);
  const full = await redrawn(page, "lod-full.png");
  assert.equal(simple.simplified, true, "the hanging sheet, far off, is drawn simplified");
  assert.equal(full.simplified, false, "full mesh always draws every triangle");
  assert.equal(full.triangles, 7938);
  const d = await pixelDiff(page, full.png, simple.png);
  console.log(
    `simplified (${simple.triangles} triangles) against full (${full.triangles}): ${d.differ} of ${d.total} pixels differ ` +
      `(the cloth covers ${d.lit}, ${d.outline} of them on its outline)`,
  );
  // No particle moves by half a pixel and no colour by more than 2 levels
  // (the comparison's threshold is 24), so only pixels on the outline may
  // change.
  assert.ok(d.lit > 0.1 * d.total, `the cloth is drawn (${d.lit} pixels)`);
  assert.ok(d.differ <= d.outline, `${d.differ} pixels differ, more than the outline's ${d.outline}`);
  assert.deepEqual(problems, []);
  await page.close();
  await fetch(`${base}/api/v1/sessions/${id}`, { method: "DELETE" });
});

test("viewer: the canvas around the cloth draws the picture of a canvas over the whole view", async () => {
  const problems = [];
  const { page, id } = await pausedLargeSheet(problems);
  await page.evaluate(() => (window.telar.view.wholeCanvas = false));
  const part = await redrawn(page, "region-part.png");
  await page.evaluate(() => (window.telar.view.wholeCanvas = true));
  const whole = await redrawn(page, "region-whole.png");
  assert.deepEqual(whole.canvas, [1024, 768]);
  assert.ok(part.canvas[0] * part.canvas[1] < 0.5 * 1024 * 768, `the canvas covers the cloth only: ${part.canvas}`);
  // Strict: a pixel differs if any of its channels does by more than 1.
  const d = await pixelDiff(page, whole.png, part.png, 3);
  console.log(`canvas ${part.canvas.join(" x ")} against 1024 x 768: ${d.differ} of ${d.total} pixels differ (the cloth covers ${d.lit})`);
  assert.ok(d.lit > 0.1 * d.total, `the cloth is drawn (${d.lit} pixels)`);
  // The same pixels but for rounding on the outline (the two projections
  // differ in the last bits).
  assert.ok(d.differ <= 0.02 * d.outline, `${d.differ} pixels differ (the outline has ${d.outline})`);
  assert.deepEqual(problems, []);
  await page.close();
  await fetch(`${base}/api/v1/sessions/${id}`, { method: "DELETE" });
});

test("viewer: frames drawn per second, 64 x 64 at 60 fps on 1024 x 768", async () => {
  const problems = [];
  const page = await newPage(problems);
  await page.setViewportSize({ width: 1400, height: 1000 });
  await createFromPreset(page, "large");
  await page.evaluate(() => window.telar.setCanvasSize(1024, 768));
  await page.waitForTimeout(1000);
  const [f0, r0, t0] = await page.evaluate(() => [window.telar.framesDrawn, window.telar.framesReceived, performance.now()]);
  await page.waitForTimeout(10000);
  const [f1, r1, t1] = await page.evaluate(() => [window.telar.framesDrawn, window.telar.framesReceived, performance.now()]);
  const secs = (t1 - t0) / 1000;
  const size = await page.evaluate(() => {
    const v = document.getElementById("gl").getBoundingClientRect();
    const c = document.getElementById("gl-canvas");
    return [v.width, v.height, c.width, c.height];
  });
  console.log(
    `viewer fps: ${((f1 - f0) / secs).toFixed(1)} frames drawn/s, ${((r1 - r0) / secs).toFixed(1)} frames received/s ` +
      `(64 x 64 cloth streaming at 60 fps, view ${size[0]} x ${size[1]}, its canvas ${size[2]} x ${size[3]} around the cloth, headless chromium, software WebGL)`,
  );
  assert.deepEqual(size.slice(0, 2), [1024, 768]);
  assert.ok(f1 > f0, "no frames drawn");
  assert.deepEqual(problems, []);
  await page.close();
});
