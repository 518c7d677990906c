#!/usr/bin/env python3
"""Compare the last frames of extended XYZ files particle by particle.

Usage: compare_shapes.py REFERENCE.xyz OTHER.xyz [OTHER.xyz ...]

For each OTHER, prints the largest distance of a particle from where it is
in REFERENCE's last frame, in metres and as a fraction of the cloth's size
(the largest extent of REFERENCE's first frame, the flat cloth). Plain
Python, no packages: it reads the `pos` columns (2 to 4) only.
"""
import math
import sys


def frames(path):
    with open(path) as f:
        lines = f.read().splitlines()
    out, at = [], 0
    while at < len(lines) and lines[at].strip():
        n = int(lines[at])
        rows = lines[at + 2 : at + 2 + n]
        out.append([tuple(float(c) for c in r.split()[1:4]) for r in rows])
        at += n + 2
    return out


def main(argv):
    if len(argv) < 3:
        print(__doc__, file=sys.stderr)
        return 2
    ref = frames(argv[1])
    first, last = ref[0], ref[-1]
    size = max(max(p[k] for p in first) - min(p[k] for p in first) for k in range(3))
    for path in argv[2:]:
        other = frames(path)[-1]
        if len(other) != len(last):
            print(f"{path}: {len(other)} particles, the reference has {len(last)}")
            return 1
        worst = max(math.dist(p, q) for p, q in zip(last, other))
        print(f"{path}: largest distance {worst:.3e} m = {worst / size:.3e} of the cloth's size {size} m")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
