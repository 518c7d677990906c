// The viewer against `telar serve --auth tokens`: it asks for a token,
// keeps it in the tab's session storage only, creates a session and
// streams it (through a ticket), and shows another token's session as
// refused, not as a broken page.
//
//   TELAR_BIN=target/debug/telar node --test tests/e2e/auth.test.mjs

import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import { execFileSync } from "node:child_process";
import { resolve, dirname } from "node:path";
import { fileURLToPath } from "node:url";
import { startServer, launchChromium } from "./harness.mjs";

const here = dirname(fileURLToPath(import.meta.url));
const bin = resolve(here, "../..", process.env.TELAR_BIN || "target/debug/telar");

let server, browser, chromiumHandle;

const makeToken = (dataDir, name) =>
  execFileSync(bin, ["token", "create", "--name", name, "--data-dir", dataDir], { encoding: "utf8" }).trim();

before(async () => {
  server = await startServer(bin, {
    args: ["--auth", "tokens"],
    prepare: (dir) => ({ alice: makeToken(dir, "alice"), bob: makeToken(dir, "bob") }),
  });
  chromiumHandle = await launchChromium();
  browser = chromiumHandle.browser;
});

after(async () => {
  if (chromiumHandle) await chromiumHandle.close();
  if (server) server.stop();
});

test("viewer with auth: enter a token, create, stream; another token's session is refused", async () => {
  const { alice, bob } = server.prepared;
  const base = server.base;
  const problems = [];
  const page = await browser.newPage();
  page.on("pageerror", (e) => problems.push(`page error: ${e.message}`));

  // Bob's session, made over REST.
  const r = await fetch(`${base}/api/v1/sessions`, {
    method: "POST",
    headers: { "Content-Type": "application/json", Authorization: `Bearer ${bob}` },
    body: JSON.stringify({
      spec: {
        version: 1,
        grid: { nx: 6, ny: 6, spacing: 0.1, orientation: "vertical" },
        springs: { topology: 8, stiffness: 500 },
        damping: 0.5,
        pins: { preset: "top_edge" },
        integrator: { method: "beeman", dt: 0.001 },
        run: { duration: 100, record_interval: 0.01 },
      },
    }),
  });
  assert.equal(r.status, 201, await r.clone().text());
  const bobs = (await r.json()).id;

  // The page asks for a token (its runs list got 401).
  await page.goto(base + "/");
  await page.waitForSelector("#auth:not([hidden])", { timeout: 10000 });
  assert.match(await page.locator("#auth-why").textContent(), /needs an API token/);
  await page.fill("#token", alice);
  await page.click("#token-save");
  await page.waitForSelector("#auth[hidden]", { state: "attached", timeout: 10000 });
  assert.equal(await page.evaluate(() => sessionStorage.getItem("telar-token")), alice);
  assert.equal(await page.evaluate(() => localStorage.length), 0, "nothing in local storage");

  // Alice creates a session and it streams.
  await page.selectOption("#preset", "two-corners");
  await page.click("#create");
  await page.waitForFunction(() => window.telar.sessionId && window.telar.framesDrawn > 3, null, { timeout: 15000 });
  const mine = await page.evaluate(() => window.telar.sessionId);
  assert.notEqual(mine, bobs);
  // The runs list shows hers, not Bob's.
  await page.click("#runs-refresh");
  await page.waitForSelector(`#runs-list li[data-id="${mine}"]`, { timeout: 10000 });
  assert.equal(await page.locator(`#runs-list li[data-id="${bobs}"]`).count(), 0);

  // Bob's session, asked for by Alice: refused as if it did not exist.
  await page.goto(`${base}/?session=${bobs}`);
  await page.waitForSelector("#banner:not([hidden])", { timeout: 10000 });
  const text = await page.locator("#banner").textContent();
  assert.match(text, new RegExp(`Cannot join session ${bobs}: not_found`), text);
  assert.equal(await page.evaluate(() => window.telar.sessionId), null, "not joined");
  assert.deepEqual(problems, []);
  await page.close();
});
