// The realtime estimate of every preset of the viewer (static/presets.js)
// and of the README's quick try, from a running server:
//
//   node scripts/preset_estimates.mjs [URL]     (default http://127.0.0.1:8080)
//
// Each is created as a realtime session on one thread at speed 1, its
// `realtime_estimate` read from the answer (the server steps a copy of the
// cloth for about 25 ms: docs/server.md), then deleted, one at a time so
// that no preset is measured beside another. Prints a table of the steps
// a second each needs and what the server measured, and the factor
// (measured / needed: 1.5 or more is the margin the viewer's presets are
// meant to keep on one core). A measure of the machine at that moment, not
// a test: exits 1 only when the server cannot be asked.
import { MESH_PRESETS, PRESETS } from "../static/presets.js";

const url = (process.argv[2] ?? "http://127.0.0.1:8080").replace(/\/$/, "");

const quickTry = {
  id: "readme-quick-try",
  label: "README quick try",
  spec: {
    version: 1,
    grid: { nx: 15, ny: 15, spacing: 0.1, orientation: "vertical" },
    springs: { stiffness: 10000 },
    damping: 0.99,
    pins: { preset: "top_corners" },
    integrator: { method: "beeman", dt: 1e-3 },
  },
};

async function call(method, path, body) {
  const r = await fetch(url + path, {
    method,
    headers: body ? { "content-type": "application/json" } : {},
    body: body ? JSON.stringify(body) : undefined,
  });
  const text = await r.text();
  return { status: r.status, body: text ? JSON.parse(text) : null };
}

const rows = [];
const all = [...PRESETS, ...MESH_PRESETS, quickTry].filter(
  (p, k, list) => list.findIndex((q) => q.id === p.id) === k,
);
for (const p of all) {
  const { status, body } = await call("POST", "/api/v1/sessions", {
    spec: p.spec,
    mode: "realtime",
    speed: 1,
    threads: 1,
  });
  if (status !== 201) {
    rows.push([p.id, `refused: ${status} ${body?.error?.code}: ${body?.error?.message}`]);
    continue;
  }
  await call("DELETE", `/api/v1/sessions/${body.id}`);
  const e = body.realtime_estimate;
  rows.push([
    p.id,
    String(body.particles),
    e.needed_steps_per_second.toExponential(2),
    e.measured_steps_per_second.toExponential(2),
    e.factor.toFixed(1),
    e.factor >= 1.5 ? "" : "below 1.5",
  ]);
}
const head = ["preset", "particles", "needed steps/s", "measured steps/s", "factor", ""];
console.log(`| ${head.join(" | ")} |`);
console.log(`|${head.map(() => "---").join("|")}|`);
for (const r of rows) console.log(`| ${r.join(" | ")} |`);
