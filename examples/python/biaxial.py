"""A biaxial test, the lecture's constitutive framework measured: 300 disks compressed
isotropically without friction (dense), then sheared with friction μ = 0.5, the top and bottom
walls closing at ε̇₁ = 0.1/s while the side walls hold σ₃ = 10 Pa. Prints the peak and the steady
state sable reports (shear.csv) and plots sin φ and ε_v against ε_q (biaxial.png).

    python3 examples/python/biaxial.py [OUT_DIR]
"""

import csv
import math
import pathlib
import sys

import matplotlib.pyplot as plt

import sable

out = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "out/biaxial")
out.mkdir(parents=True, exist_ok=True)

BOX = 0.026  # m
walls = [
    {"point": [0.0, 0.0], "normal": [1.0, 0.0]},
    {"point": [BOX, 0.0], "normal": [-1.0, 0.0]},
    {"point": [0.0, 0.0], "normal": [0.0, 1.0]},
    {"point": [0.0, BOX], "normal": [0.0, -1.0]},
]
glass = {"name": "glass", "density": 2500.0, "normal_stiffness": 1.0e4, "restitution": 0.1}
prepare = {
    "dimension": 2,
    "seed": 3,
    "domain": {"lo": [0.0, 0.0], "hi": [BOX, BOX]},
    "material": [glass],
    "wall": walls,
    "random": [{"count": 300, "grading": {"kind": "classes", "diameters": [1.0e-3, 1.4e-3], "fractions": [1.0, 1.0], "by": "number"}}],
    "compression": {"stress": 10.0, "max_speed": 0.05},
    "time": {"duration": 3.0, "output_interval": 0.01, "stop_kinetic_energy": 1e-8},
}
sable.run(sable.Scene.from_dict(prepare), out / "prepare", frames="none", overwrite=True)

shear = {
    "dimension": 2,
    # Room for the side walls to move out as the packing dilates.
    "domain": {"lo": [-0.01, -0.01], "hi": [BOX + 0.01, BOX + 0.01]},
    "material": [{**glass, "friction": 0.5}],
    "wall": walls,
    "initial": {"checkpoint": str(out / "prepare" / "checkpoint.bin"), "walls": "checkpoint"},
    "triaxial": {"axis": 1, "strain_rate": 0.1},
    "compression": {"stress": 10.0, "max_speed": 0.05},
    "time": {"duration": 3.0, "output_interval": 0.02},
}
sable.run(sable.Scene.from_dict(shear), out / "shear", frames="none", overwrite=True)

summary = {row["quantity"]: float(row["value"]) for row in csv.DictReader(open(out / "shear" / "shear.csv"))}
print(f"peak: φ = {summary['phi_peak_deg']:.1f}° at ε_q = {summary['eps_q_peak']:.3f}, ψ = {summary['psi_peak_deg']:.1f}°")
print(f"steady state: φ* = {summary['phi_steady_deg']:.1f}° ± {summary['phi_steady_spread_deg']:.1f}° "
      f"from ε_q = {summary['eps_q_steady']:.3f}, ψ = {summary['psi_end_deg']:.1f}° at the end"
      + ("" if summary["steady"] else " (not steady yet: shear further)"))

series = sable.read_series(out / "shear" / "series.csv")
figure, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(6, 6))
top.plot(series["eps_q"], series["sin_phi"])
top.axhline(math.sin(math.radians(summary["phi_steady_deg"])), color="grey", ls="--", label="steady state")
top.legend()
top.set_ylabel(r"$\sin\varphi = q/p$")
bottom.plot(series["eps_q"], series["eps_v"])
bottom.set_ylabel(r"$\varepsilon_v$ (compression positive)")
bottom.set_xlabel(r"$\varepsilon_q = \varepsilon_1 - \varepsilon_3$")
figure.savefig(out / "biaxial.png", dpi=100)
print(f"wrote {out / 'biaxial.png'}")
