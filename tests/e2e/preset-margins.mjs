// How far each preset of the viewer, and the README's quick try, is from
// losing realtime on one core: each is created as a realtime session at
// speed 1 on one thread, and its realtime estimate (the steps a second a
// copy of its cloth took on this server, against speed / dt) is printed.
//
//   cargo build --release
//   TELAR_BIN=target/release/telar node tests/e2e/preset-margins.mjs [--min M]
//
// The server is started on a free port with a fresh data directory. The
// figures are of this machine under its load of the moment: other work
// only lowers them. With --min M it exits 1 when a spec's factor is
// below M (the target is 1.5, for a release build); without it, it only
// fails when a spec is refused. The test command runs it on the debug
// build, without --min, to keep it working: a debug build's factors are
// not the ones that count.

import { readFileSync } from "node:fs";
import { resolve, dirname } from "node:path";
import { fileURLToPath } from "node:url";
import { startServer } from "./harness.mjs";

const here = dirname(fileURLToPath(import.meta.url));
const root = resolve(here, "../..");
const bin = process.env.TELAR_BIN ?? resolve(root, "target/release/telar");
const at = process.argv.indexOf("--min");
const min = at > 0 ? Number(process.argv[at + 1]) : null;
if (min !== null && !(min > 0)) {
  console.error("preset-margins: --min needs a positive number");
  process.exit(2);
}

// The README's quick try: the spec of its first `curl ... -d '{...}'`.
function quickTry() {
  const readme = readFileSync(resolve(root, "README.md"), "utf8");
  const section = readme.slice(readme.indexOf("## Quick try"));
  const body = section.match(/-d '(\{"spec"[\s\S]*?\})'/);
  if (!body) throw new Error("README.md: no quick-try curl body under ## Quick try");
  return JSON.parse(body[1]).spec;
}

const { PRESETS } = await import(resolve(root, "static/presets.js"));
const specs = [{ id: "README quick try", spec: quickTry() }, ...PRESETS.map((p) => ({ id: p.id, spec: p.spec }))];

const server = await startServer(bin);
let below = 0;
let failed = 0;
try {
  console.log("spec | particles | steps/s needed | steps/s measured | factor (1 thread)");
  console.log("---|---|---|---|---");
  for (const { id, spec } of specs) {
    const r = await fetch(`${server.base}/api/v1/sessions`, {
      method: "POST",
      headers: { "content-type": "application/json" },
      body: JSON.stringify({ spec, mode: "realtime", speed: 1, threads: 1 }),
    });
    const s = await r.json();
    if (r.status !== 201) {
      console.log(`${id} | refused: ${r.status} ${JSON.stringify(s)}`);
      failed += 1;
      continue;
    }
    await fetch(`${server.base}/api/v1/sessions/${s.id}`, { method: "DELETE" });
    const e = s.realtime_estimate;
    const f = e.factor;
    if (min !== null && f < min) below += 1;
    const mark = min !== null && f < min ? ` (below ${min})` : "";
    console.log(
      `${id} | ${s.particles} | ${e.needed_steps_per_second.toExponential(2)} | ` +
        `${e.measured_steps_per_second.toExponential(2)} | ${f.toFixed(2)}${mark}`,
    );
  }
} finally {
  server.stop();
}
if (failed > 0 || below > 0) {
  console.error(`preset-margins: ${failed} refused, ${below} below ${min}`);
  process.exit(1);
}
