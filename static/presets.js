// Presets of the start form: the report's set-ups (examples/*.json), a flag
// in gusty wind, three fabrics and a large cloth for measuring the viewer.
//
// Every preset runs in realtime at speed 1 (the large one needs a release
// build of the server to keep up), so its time step is large
// (1e-3 s or 5e-4 s, where the report's own runs use 1e-5 s). Beeman, the
// default integrator, is stable for dt < sqrt(3) / omega_max with
// omega_max = sqrt(2 k_max / m), k_max the sum of the spring stiffnesses at
// the centre particle (8 springs for topology 8, 12 for topology 12), and
// linear drag also needs dt < 2 m / (c + k_f + 2 sum kd). The server checks
// both bounds and refuses a spec that breaks one (field spec.integrator.dt).
//
// `run.duration` does not stop a realtime session (it runs until stopped);
// it only has to keep duration / record_interval within the server's limit.

const base = (over) => ({
  version: 1,
  particle_mass: 1.0,
  gravity: [0, -9.8, 0],
  integrator: { method: "beeman", dt: 1e-3 },
  run: { duration: 600.0, record_interval: 0.01 },
  seed: 1,
  ...over,
});

// The report's set-ups, as in examples/, at dt 1e-3 s instead of 1e-5 s.
// k = 10000 N/m, topology 8, m = 1 kg: k_max = 80000 N/m,
// omega_max = 400 rad/s, so dt < 4.3e-3 s.
const report = (grid, damping, pins) =>
  base({
    grid: { spacing: 0.1, ...grid },
    springs: { topology: 8, stiffness: 10000, damper: 0 },
    damping,
    pins,
  });

// Fabrics: a 32 x 32 vertical sheet, spacing 0.05 m (1.55 m square), hung
// from its top corners. The mass per particle is the areal density times
// the cell area (0.05 m)^2 = 0.0025 m^2:
//   silk   ~ 60 g/m^2  -> 1.5e-4 kg; soft (k = 20 N/m), no bending springs
//          (topology 8) so it folds freely; little air drag (c = 2e-4 kg/s).
//          k_max = 8 * 20 = 160 N/m, omega_max = 1461 rad/s, dt < 1.19e-3 s.
//   cotton ~ 150 g/m^2 -> 3.75e-4 kg; k = 60 N/m with bend springs
//          (topology 12) for some body; c = 5e-4 kg/s.
//          k_max = 12 * 60 = 720 N/m, omega_max = 1960 rad/s, dt < 8.8e-4 s.
//   denim  ~ 400 g/m^2 -> 1e-3 kg; stiff (k = 200 N/m), topology 12, heavy
//          drag (c = 1e-3 kg/s): it hangs stiffly and settles fast.
//          k_max = 2400 N/m, omega_max = 2191 rad/s, dt < 7.9e-4 s.
// All three use dt = 5e-4 s (2000 steps per simulated second) and a small
// spring damper (kd) against ringing; the drag bound 2 m / (c + 2 sum kd)
// stays above 1e-2 s for each.
const fabric = (mass, stiffness, topology, damping, damper) =>
  base({
    grid: { nx: 32, ny: 32, spacing: 0.05, orientation: "vertical" },
    particle_mass: mass,
    springs: { topology, stiffness, damper },
    damping,
    pins: { preset: "top_corners" },
    integrator: { method: "beeman", dt: 5e-4 },
  });

// Triangle meshes telar makes (docs/meshes.md), 5 g a vertex at spacing
// 0.05 m (2 kg/m^2 or so), k = 100 N/m. A vertex has at most about 12
// springs (6 edges, 6 bends): k_max = 1200 N/m, omega_max = 693 rad/s,
// dt < 2.5e-3 s; dt = 1e-3 s.
const shape = (mesh, over) =>
  base({
    mesh: { spacing: 0.05, ...mesh },
    particle_mass: 0.005,
    springs: { stiffness: 100, damper: 0 },
    damping: 0.002,
    ...over,
  });
// Turns a shape from the x-z plane into x-y, its z = 0 edge on top.
const upright = { rotate: [90, 0, 0] };

export const MESH_PRESETS = [
  {
    id: "mesh-disc-sphere",
    label: "Mesh: a disc draped over a sphere",
    spec: shape(
      { builtin: "disc", radius: 0.5, transform: { translate: [0, 0.32, 0] } },
      { obstacles: [{ shape: "sphere", center: [0, 0, 0], radius: 0.3, thickness: 0.01, friction: 0.3 }] },
    ),
  },
  {
    id: "mesh-flag-hole",
    label: "Mesh: a flag with a hole, on its pole",
    spec: shape(
      { builtin: "rectangle_with_hole", size: [1.2, 0.8], inner_radius: 0.15, transform: upright },
      {
        pins: { inside_box: { min: [-0.01, -1, -0.01], max: [0.01, 0.01, 0.01] } },
        wind: { viscosity: 0.01, velocity: [2.0, 0.0, 1.0] },
      },
    ),
  },
  {
    id: "mesh-sleeve",
    label: "Mesh: a sleeve (tube) hung by its top",
    spec: shape({ builtin: "tube", radius: 0.15, length: 0.6 }, { pins: { groups: ["top"] } }),
  },
  {
    id: "mesh-panels",
    label: "Mesh: a garment's front and back panels",
    spec: shape({ builtin: "panels", size: [0.6, 0.7] }, { pins: { groups: ["front_top", "back_top"] } }),
  },
  {
    id: "mesh-annulus",
    label: "Mesh: an annulus held by its inner rim",
    spec: shape({ builtin: "annulus", radius: 0.5, inner_radius: 0.15 }, { pins: { groups: ["inner"] } }),
  },
  {
    id: "mesh-rectangle",
    label: "Mesh: a curtain (rectangle) hung by its top",
    spec: shape({ builtin: "rectangle", size: [1.0, 1.0], transform: upright }, { pins: { groups: ["top"] } }),
  },
];

export const PRESETS = [
  {
    id: "two-corners",
    label: "Two corners (vertical, hung by its top corners)",
    spec: report({ nx: 15, ny: 15, orientation: "vertical" }, 0.99, { preset: "top_corners" }),
  },
  {
    id: "forces-over-time",
    label: "Forces over time (horizontal, top edge pinned)",
    spec: report({ nx: 15, ny: 15, orientation: "horizontal" }, 0.99, { preset: "top_edge" }),
  },
  {
    id: "damping-vs-kinetic-energy",
    label: "Damping vs kinetic energy (damping 1.0)",
    spec: report({ nx: 15, ny: 15, orientation: "horizontal" }, 1.0, { preset: "top_edge" }),
  },
  {
    id: "rest-vs-support",
    label: "Rest vs support (10 x 10, five pins)",
    spec: report({ nx: 10, ny: 10, orientation: "horizontal" }, 0.5, {
      points: [[0, 0], [2, 0], [5, 0], [7, 0], [9, 0]],
    }),
  },
  {
    id: "separation-vs-k",
    label: "Separation vs k (horizontal, top corners)",
    spec: report({ nx: 15, ny: 15, orientation: "horizontal" }, 0.99, { preset: "top_corners" }),
  },
  {
    // examples/flag-in-gusty-wind.json at dt 1e-3 s: topology 12,
    // k = 5000 N/m, k_max = 60000 N/m, omega_max = 346 rad/s, dt < 5.0e-3 s.
    id: "flag",
    label: "Flag in gusty wind (30 x 20, left edge on its pole)",
    spec: base({
      grid: { nx: 30, ny: 20, spacing: 0.1, orientation: "vertical" },
      springs: { topology: 12, stiffness: 5000, damper: 0 },
      damping: 0.05,
      wind: {
        viscosity: 0.5,
        velocity: [2.0, 0.0, 1.0],
        gusts: { every_steps: 100, step: [0.2, 0.05, 0.3], max: [4.0, 1.0, 3.0] },
      },
      pins: { preset: "left_edge" },
    }),
  },
  {
    // examples/drape-sphere.json: a 1.5 m square of 10 g particles falls
    // onto a ball of radius 0.25 m standing on the floor and drapes over it
    // onto the floor; self-collision keeps its folds apart. Topology 12,
    // k = 500 N/m (bend 20): k_max = 4080 N/m, omega_max = 903 rad/s,
    // dt < 1.9e-3 s; dt = 5e-4 s. The repulsion's bound m / (2 dt^2) =
    // 2e4 N/m is well above its k = 500 N/m.
    id: "drape-sphere",
    label: "Drape over a sphere (31 x 31, obstacles, self-collision)",
    spec: base({
      grid: { nx: 31, ny: 31, spacing: 0.05, orientation: "horizontal" },
      particle_mass: 0.01,
      springs: { topology: 12, stiffness: 500, bend: 20, damper: 0 },
      damping: 0.02,
      pins: { preset: "none" },
      integrator: { method: "beeman", dt: 5e-4 },
      obstacles: [
        { shape: "sphere", center: [0.75, -0.45, 0.75], radius: 0.25, thickness: 0.01, friction: 0.4 },
        { shape: "plane", point: [0, -0.7, 0], normal: [0, 1, 0], thickness: 0.01, friction: 0.6 },
      ],
      self_collision: { thickness: 0.02, stiffness: 500 },
    }),
  },
  { id: "silk", label: "Silk (32 x 32)", spec: fabric(1.5e-4, 20, 8, 2e-4, 2e-4) },
  { id: "cotton", label: "Cotton (32 x 32)", spec: fabric(3.75e-4, 60, 12, 5e-4, 5e-4) },
  { id: "denim", label: "Denim (32 x 32)", spec: fabric(1e-3, 200, 12, 1e-3, 1e-3) },
  {
    // The viewer's load test: 4096 particles, 60 frames a second. A sheet
    // 3.15 m square (spacing 0.05 m) of 10 g particles (4 kg/m^2, a heavy
    // canvas) hung along its top edge. The top row carries the 63 rows
    // below it: strain = 63 m g / (k L0) = 8 % at k = 1500 N/m.
    // k_max = 8 k = 12000 N/m, omega_max = sqrt(2 k_max / m) = 1549 rad/s,
    // so dt < sqrt(3) / omega_max = 1.1e-3 s; dt = 1e-3 s. Drag only
    // (c = 2e-3 kg/s, c / m = 0.2 /s): spring dampers and wind depend on
    // velocity, which doubles the cost of a Beeman step, and the server's
    // share of a small machine should stay low while the page is measured.
    id: "large",
    label: "Large sheet (64 x 64, top edge)",
    spec: base({
      integrator: { method: "beeman", dt: 1e-3 },
      grid: { nx: 64, ny: 64, spacing: 0.05, orientation: "vertical" },
      particle_mass: 0.01,
      springs: { topology: 8, stiffness: 1500, damper: 0 },
      damping: 2e-3,
      pins: { preset: "top_edge" },
    }),
  },
  ...MESH_PRESETS,
];
