#!/usr/bin/env python3
"""A LAMMPS/LIGGGHTS data file (atom_style granular) from a frame of sable's CSV output, so that
LIGGGHTS starts from the state sable starts from:

    sable run settle_3d.toml --out s0 --frames csv     # or any run whose frame 0 is wanted
    python3 data_from_frame.py s0/frames/000000.csv settle_3d.toml > settle_3d.data

The box and the density are read from the scene's [domain] and its first [[material]]."""
import csv
import sys
import tomllib

frame, scene = sys.argv[1], sys.argv[2]
with open(scene, "rb") as f:
    s = tomllib.load(f)
lo, hi = s["domain"]["lo"], s["domain"]["hi"]
density = s["material"][0]["density"]
rows = list(csv.DictReader(open(frame)))
print(f"sable frame {frame} of {scene}\n\n{len(rows)} atoms\n1 atom types\n")
for a, name in enumerate("xyz"):
    print(f"{lo[a]!r} {hi[a]!r} {name}lo {name}hi")
print("\nAtoms\n")
for r in rows:
    # id type diameter density x y z (ids from 1)
    print(int(r["id"]) + 1, 1, repr(2 * float(r["r"])), density, r["x"], r["y"], r["z"])
