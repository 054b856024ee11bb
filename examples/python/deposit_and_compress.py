"""Deposit 300 disks under gravity, compress them isotropically with four servo walls, read the
stress and plot the normal force distribution: sable's Python module end to end
(docs/python.md).

    python3 examples/python/deposit_and_compress.py [OUT_DIR]
"""

import pathlib
import sys

import matplotlib.pyplot as plt
import numpy as np

import sable

out = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "out/python")
out.mkdir(parents=True, exist_ok=True)

BOX = 0.03  # m
scene = {
    "dimension": 2,
    "seed": 1,
    "gravity": [0.0, -9.81],
    "domain": {"lo": [0.0, 0.0], "hi": [BOX, BOX]},
    "material": [{"name": "glass", "density": 2500.0, "normal_stiffness": 1.0e4, "restitution": 0.3, "friction": 0.3}],
    "wall": [
        {"point": [0.0, 0.0], "normal": [1.0, 0.0]},
        {"point": [BOX, 0.0], "normal": [-1.0, 0.0]},
        {"point": [0.0, 0.0], "normal": [0.0, 1.0]},
        {"point": [0.0, BOX], "normal": [0.0, -1.0]},
    ],
    "random": [{"count": 300, "grading": {"kind": "classes", "diameters": [1.0e-3, 1.4e-3], "fractions": [1.0, 1.0], "by": "number"}}],
    "time": {"duration": 1.0, "output_interval": 0.01},
}


def settle(sim, done):
    """Steps an output interval at a time until done(measurement) or the scene's end."""
    interval = max(1, round(0.01 / sim.dt))
    m = sim.measure()
    while sim.step_index < sim.n_steps and not done(m):
        sim.step(interval)
        m = sim.measure()
    return m


# 1. Deposit until at rest.
sim = sable.Simulation(sable.Scene.from_dict(scene))
m = settle(sim, lambda m: m["step"] > 0 and m["ke_trans"] + m["ke_rot"] < 1e-9)
print(f"deposited ({sim.backend}): t = {m['t']:.3f} s, packing fraction {m['packing_fraction']:.3f}")
sim.write_checkpoint(out / "deposit.bin")

# 2. Compress the deposit to 10 Pa (per metre of thickness) on the walls, without gravity, until
#    the walls hold it and the grains are at rest (p below is the contact stress in the box).
compression = {key: value for key, value in scene.items() if key != "random"}
compression.update(
    gravity=[0.0, 0.0],
    initial={"checkpoint": str(out / "deposit.bin")},
    compression={"stress": 10.0, "max_speed": 0.1, "gain": 1.0},
    time={"duration": 3.0, "output_interval": 0.01},
)
sim = sable.Simulation(sable.Scene.from_dict(compression))
m = settle(sim, lambda m: m["servo_error"] is not None and abs(m["servo_error"]) < 0.01 and m["ke_trans"] + m["ke_rot"] < 1e-8)
print(f"compressed: t = {m['t']:.3f} s, p = {m['p']:.3f} Pa, q/p = {m['q'] / m['p']:.3f}, "
      f"packing fraction {m['packing_fraction']:.3f}, z = {m['z_non_rattlers']:.2f} among non-rattlers")
print("stress tensor (Pa):\n", m["stress"])

# 3. The normal force distribution of the particle contacts.
c = sim.contacts()
f = c["normal_force"][~c["wall"]]
f = f[f > 0] / f[f > 0].mean()
density, edges = np.histogram(f, bins=20, density=True)
centres = 0.5 * (edges[1:] + edges[:-1])
plt.semilogy(centres[density > 0], density[density > 0], "o-")
plt.xlabel(r"$f_n / \langle f_n \rangle$")
plt.ylabel("probability density")
plt.title(f"{len(f)} contacts at p = {m['p']:.2f} Pa")
plt.savefig(out / "force_distribution.png", dpi=100)
print(f"wrote {out / 'force_distribution.png'}")
