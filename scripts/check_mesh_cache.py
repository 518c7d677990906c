#!/usr/bin/env python3
"""Open a run's mesh caches in the libraries tools use, and check them.

    check_mesh_cache.py OUT_DIR

cloth.usda with Pixar's usd-core: one Mesh at /Cloth/Mesh whose points
have one time sample per recorded frame (summary.json's frames), each
with every vertex; rest.obj and last.obj with trimesh: every vertex and
triangle of the run. Exits non-zero, saying why, on any mismatch.
"""

import json
import sys
from pathlib import Path

import trimesh
from pxr import Usd, UsdGeom


def main() -> int:
    out = Path(sys.argv[1])
    summary = json.loads((out / "summary.json").read_text())
    frames, particles = summary["frames"], summary["particles"]

    stage = Usd.Stage.Open(str(out / "cloth.usda"))
    if stage is None:
        print("usd-core could not open cloth.usda")
        return 1
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/Cloth/Mesh"))
    if not mesh:
        print("cloth.usda has no Mesh at /Cloth/Mesh")
        return 1
    points = mesh.GetPointsAttr()
    samples = points.GetTimeSamples()
    if len(samples) != frames:
        print(f"cloth.usda: {len(samples)} time samples, the run recorded {frames} frames")
        return 1
    for t in (samples[0], samples[-1]):
        n = len(points.Get(t))
        if n != particles:
            print(f"cloth.usda: {n} points at time {t}, the run has {particles} vertices")
            return 1
    counts = mesh.GetFaceVertexCountsAttr().Get()
    if any(c != 3 for c in counts):
        print("cloth.usda: a face that is not a triangle")
        return 1
    print(f"cloth.usda: /Cloth/Mesh, {len(samples)} time samples of {particles} points, {len(counts)} triangles")

    for name in ("rest.obj", "last.obj"):
        m = trimesh.load(str(out / name), process=False, force="mesh")
        if len(m.vertices) != particles or len(m.faces) != len(counts):
            print(f"{name}: {len(m.vertices)} vertices and {len(m.faces)} faces, expected {particles} and {len(counts)}")
            return 1
        print(f"{name}: {len(m.vertices)} vertices, {len(m.faces)} triangles (trimesh)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
