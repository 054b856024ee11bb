#!/usr/bin/env python3
"""The packing fraction and coordination of a settled bed, computed the same way for both codes
from their final states: a sable frame (CSV) or a LIGGGHTS dump (`write_dump ... id radius x y z`).

    python3 bed.py s/frames/000050.csv    # sable
    python3 bed.py final.dump             # LIGGGHTS
    python3 bed.py s/frames/000050.csv 6  # sable, every number rounded to 6 significant digits

LIGGGHTS' write_dump prints 6 significant digits by default (%g): positions to some 10⁻⁸ m,
about a settled bed's overlaps, so contacts are lost. settle_3d.in dumps 17 digits; a dump of 6
digits is compared with sable's frame rounded the same way (the optional second argument).

Packing fraction: the grains' volume inside a core box (two of the largest diameters in from the
side walls and the floor, and up to two diameters below the bed's top, the height of its highest
grain's 95th percentile), each sphere clipped to the box exactly along z and to its slab in x and y
by sampling (this file has no numpy). Coordination: z = 2 C / N over particle pairs with
|x_i − x_j| < r_i + r_j (walls left out), for all grains and for those with two contacts or more."""
import csv
import math
import sys
from collections import defaultdict


def read(path):
    if path.endswith(".csv"):
        return [(float(r["x"]), float(r["y"]), float(r["z"]), float(r["r"])) for r in csv.DictReader(open(path))]
    return read_dump(path)


def rounded(grains, digits):
    return [tuple(float(f"{v:.{digits}g}") for v in g) for g in grains]


def read_dump(path):
    lines = open(path).read().split("\n")
    head = lines.index(next(l for l in lines if l.startswith("ITEM: ATOMS")))
    cols = lines[head].split()[2:]
    at = {c: k for k, c in enumerate(cols)}
    out = []
    for line in lines[head + 1:]:
        f = line.split()
        if f:
            out.append((float(f[at["x"]]), float(f[at["y"]]), float(f[at["z"]]), float(f[at["radius"]])))
    return out


def contacts(grains):
    cell = 2 * max(g[3] for g in grains)
    grid = defaultdict(list)
    for i, (x, y, z, r) in enumerate(grains):
        grid[(int(x // cell), int(y // cell), int(z // cell))].append(i)
    count = [0] * len(grains)
    for i, (x, y, z, r) in enumerate(grains):
        c = (int(x // cell), int(y // cell), int(z // cell))
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                for dz in (-1, 0, 1):
                    for j in grid.get((c[0] + dx, c[1] + dy, c[2] + dz), ()):
                        if j > i:
                            xj, yj, zj, rj = grains[j]
                            if (x - xj) ** 2 + (y - yj) ** 2 + (z - zj) ** 2 < (r + rj) ** 2:
                                count[i] += 1
                                count[j] += 1
    return count


def cap_volume(r, h):
    """Volume of a sphere cap of height h (0 ≤ h ≤ 2r)."""
    h = min(max(h, 0.0), 2 * r)
    return math.pi * h * h * (3 * r - h) / 3


def packing_fraction(grains, lo, hi, samples=24):
    """Solid volume in the box [lo, hi]: slices of each sphere along z clipped exactly, the x–y
    clipping by a midpoint rule on each slice's disk."""
    solid = 0.0
    for x, y, z, r in grains:
        if x + r < lo[0] or x - r > hi[0] or y + r < lo[1] or y - r > hi[1] or z + r < lo[2] or z - r > hi[2]:
            continue
        inside_xy = lo[0] <= x - r and x + r <= hi[0] and lo[1] <= y - r and y + r <= hi[1]
        if inside_xy:
            solid += cap_volume(r, min(hi[2], z + r) - (z - r)) - cap_volume(r, max(lo[2], z - r) - (z - r))
            continue
        z0, z1 = max(lo[2], z - r), min(hi[2], z + r)
        dz = (z1 - z0) / samples
        for k in range(samples):
            zc = z0 + (k + 0.5) * dz
            a = math.sqrt(max(r * r - (zc - z) ** 2, 0.0))
            # The disk of radius a at (x, y) inside the x–y rectangle, on a grid of its square.
            n = samples
            h = 2 * a / n
            hits = 0
            for p in range(n):
                px = x - a + (p + 0.5) * h
                if not lo[0] <= px <= hi[0]:
                    continue
                for q in range(n):
                    py = y - a + (q + 0.5) * h
                    if lo[1] <= py <= hi[1] and (px - x) ** 2 + (py - y) ** 2 <= a * a:
                        hits += 1
            solid += hits * h * h * dz
    volume = (hi[0] - lo[0]) * (hi[1] - lo[1]) * (hi[2] - lo[2])
    return solid / volume


grains = read(sys.argv[1])
if len(sys.argv) > 2:
    grains = rounded(grains, int(sys.argv[2]))
d = 2 * max(g[3] for g in grains)
xs, ys = [g[0] for g in grains], [g[1] for g in grains]
tops = sorted(g[2] + g[3] for g in grains)
top = tops[int(0.95 * (len(tops) - 1))]
lo = (min(g[0] - g[3] for g in grains) + 2 * d, min(g[1] - g[3] for g in grains) + 2 * d, 2 * d)
hi = (max(g[0] + g[3] for g in grains) - 2 * d, max(g[1] + g[3] for g in grains) - 2 * d, top - 2 * d)
count = contacts(grains)
n, pairs = len(grains), sum(count) // 2
carrying = [c for c in count if c >= 2]
print(f"{sys.argv[1]}: {n} grains, bed top (95 %) {1e3 * top:.3f} mm")
print(f"packing fraction in x {1e3 * lo[0]:.2f}-{1e3 * hi[0]:.2f}, y {1e3 * lo[1]:.2f}-{1e3 * hi[1]:.2f}, "
      f"z {1e3 * lo[2]:.2f}-{1e3 * hi[2]:.2f} mm: {packing_fraction(grains, lo, hi):.4f}")
print(f"coordination z = 2C/N: {2 * pairs / n:.3f} ({pairs} contacts); "
      f"among the {len(carrying)} grains with 2 or more: {sum(carrying) / max(len(carrying), 1):.3f}")
