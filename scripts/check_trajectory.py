#!/usr/bin/env python3
"""Check that OVITO and ASE both read a telar run's trajectory.xyz, and agree.

Usage: check_trajectory.py RUN_DIR [--pinned N]

RUN_DIR is a folder written by `telar run SPEC --out RUN_DIR`: it holds
trajectory.xyz and summary.json. The checks:

  * ASE (`ase.io.read(path, index=':')`) and OVITO (`import_file(path)`)
    both load the file;
  * the particle count of every frame equals summary.json's "particles";
  * the frame count equals summary.json's "frames", in both readers;
  * a per-particle `strain_energy` array exists in both (ASE:
    `atoms.arrays['strain_energy']`, OVITO: `data.particles['strain_energy']`)
    and is finite;
  * the last frame's positions agree between ASE and OVITO to 1e-9;
  * the `pinned` column sums to the expected pinned count, in both: --pinned N
    if given, else the count the spec in summary.json describes (the preset
    and the explicit points, their union);
  * the last frame's Time equals summary.json's "simulated_time" when the run
    finished or came to rest.

Prints each check; exits 1 with the list of failures if any check fails, 2
if the folder cannot be read at all.
"""

import argparse
import json
import math
import sys
from pathlib import Path

POSITION_TOLERANCE = 1e-9


def expected_pins(spec):
    """Pinned particle count of a spec, mirroring src/cloth/params.rs."""
    nx, ny = spec["grid"]["nx"], spec["grid"]["ny"]
    pins = spec.get("pins", {})
    preset = pins.get("preset", "none")

    def flat(i, j):
        return j * nx + i

    sets = {
        "none": [],
        "top_edge": [flat(i, 0) for i in range(nx)],
        "top_corners": [flat(0, 0), flat(nx - 1, 0)],
        "left_edge": [flat(0, j) for j in range(ny)],
        "left_corners": [flat(0, 0), flat(0, ny - 1)],
        "corners": [flat(0, 0), flat(nx - 1, 0), flat(0, ny - 1), flat(nx - 1, ny - 1)],
        "center": [flat(nx // 2, ny // 2)],
    }
    if preset not in sets:
        raise ValueError(f"unknown pin preset {preset!r} in summary.json")
    chosen = set(sets[preset])
    chosen.update(flat(i, j) for i, j in pins.get("points", []))
    return len(chosen)


class Checks:
    def __init__(self):
        self.failures = []

    def check(self, ok, what, detail=""):
        mark = "ok  " if ok else "FAIL"
        print(f"  {mark} {what}" + (f" ({detail})" if detail else ""))
        if not ok:
            self.failures.append(what + (f": {detail}" if detail else ""))
        return ok


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path, help="folder written by `telar run --out`")
    parser.add_argument(
        "--pinned",
        type=int,
        default=None,
        help="expected pinned count (default: from the spec in summary.json)",
    )
    args = parser.parse_args()

    traj = args.run_dir / "trajectory.xyz"
    summary_path = args.run_dir / "summary.json"
    for path in (traj, summary_path):
        if not path.is_file():
            print(f"trajectory check: FAILED: {path} does not exist", file=sys.stderr)
            return 2
    try:
        summary = json.loads(summary_path.read_text())
        particles = int(summary["particles"])
        frames = int(summary["frames"])
        pinned = args.pinned if args.pinned is not None else expected_pins(summary["spec"])
        if args.pinned is None and summary.get("pinned") != pinned:
            print(
                f"trajectory check: FAILED: summary.json says {summary.get('pinned')} pinned, "
                f"the spec describes {pinned}",
                file=sys.stderr,
            )
            return 1
    except (ValueError, KeyError, TypeError) as e:
        print(f"trajectory check: FAILED: cannot read {summary_path}: {e!r}", file=sys.stderr)
        return 2

    try:
        import numpy as np
        import ase
        import ase.io
        import ovito
        from ovito.io import import_file
    except ImportError as e:
        print(f"trajectory check: FAILED: {e} (pip install ovito ase)", file=sys.stderr)
        return 2

    c = Checks()
    print(f"checking {traj}")
    print(f"  summary.json: {particles} particles, {frames} frames, {pinned} pinned expected")

    # ASE.
    print(f"ASE {ase.__version__}:")
    try:
        images = ase.io.read(str(traj), index=":")
    except Exception as e:  # noqa: BLE001 - any reader error is a failed check
        c.check(False, "ASE reads the file", repr(e))
        images = []
    if images:
        c.check(len(images) == frames, "ASE frame count equals summary frames", f"{len(images)} vs {frames}")
        counts = sorted({len(a) for a in images})
        c.check(counts == [particles], "ASE particle count of every frame equals summary particles", f"{counts} vs {particles}")
        last_ase = images[-1]
        has_se = all("strain_energy" in a.arrays for a in images)
        if c.check(has_se, "ASE has atoms.arrays['strain_energy'] in every frame", f"last frame arrays: {sorted(last_ase.arrays)}"):
            se = np.asarray(last_ase.arrays["strain_energy"], dtype=float)
            c.check(se.shape == (len(last_ase),) and bool(np.all(np.isfinite(se))), "ASE strain_energy is one finite value per particle", f"shape {se.shape}")
        if c.check("pinned" in last_ase.arrays, "ASE has atoms.arrays['pinned']"):
            total = int(np.asarray(last_ase.arrays["pinned"]).sum())
            c.check(total == pinned, "ASE pinned column sums to the expected count", f"{total} vs {pinned}")
        status = summary.get("status")
        t = last_ase.info.get("Time")
        if status in ("finished", "at_rest") and t is not None:
            sim_t = float(summary["simulated_time"])
            c.check(math.isclose(float(t), sim_t, rel_tol=1e-12, abs_tol=1e-15), "ASE last frame Time equals summary simulated_time", f"{t} vs {sim_t}")

    # OVITO.
    print(f"OVITO {'.'.join(map(str, ovito.version))}:")
    last_ovito = None
    try:
        pipeline = import_file(str(traj))
        n_frames = pipeline.source.num_frames
        c.check(n_frames == frames, "OVITO frame count equals summary frames", f"{n_frames} vs {frames}")
        data = pipeline.compute(n_frames - 1)
        names = list(data.particles.keys())
        c.check(data.particles.count == particles, "OVITO particle count of the last frame equals summary particles", f"{data.particles.count} vs {particles}")
        if c.check("strain_energy" in names, "OVITO has data.particles['strain_energy']", f"properties: {names}"):
            se = np.asarray(data.particles["strain_energy"], dtype=float)
            c.check(se.shape == (data.particles.count,) and bool(np.all(np.isfinite(se))), "OVITO strain_energy is one finite value per particle", f"shape {se.shape}")
        if c.check("pinned" in names, "OVITO has data.particles['pinned']"):
            total = int(np.asarray(data.particles["pinned"]).sum())
            c.check(total == pinned, "OVITO pinned column sums to the expected count", f"{total} vs {pinned}")
        last_ovito = np.asarray(data.particles.positions, dtype=float)
    except Exception as e:  # noqa: BLE001 - any reader error is a failed check
        c.check(False, "OVITO reads the file", repr(e))

    # Both.
    print("ASE vs OVITO:")
    if images and last_ovito is not None:
        a = np.asarray(images[-1].positions, dtype=float)
        if c.check(a.shape == last_ovito.shape, "last-frame position arrays have the same shape", f"{a.shape} vs {last_ovito.shape}"):
            diff = float(np.max(np.abs(a - last_ovito))) if a.size else 0.0
            c.check(diff <= POSITION_TOLERANCE, f"last-frame positions agree to {POSITION_TOLERANCE:g}", f"max |difference| {diff:.3e} m")
    else:
        c.check(False, "both readers produced a last frame to compare")

    if c.failures:
        print(f"trajectory check: FAILED ({len(c.failures)} of the checks):", file=sys.stderr)
        for f in c.failures:
            print(f"  - {f}", file=sys.stderr)
        return 1
    print("trajectory check: passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
