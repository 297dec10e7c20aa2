"""Sediment a bed of the paper's spheres in LAMMPS itself and write it with LAMMPS' ``write_data``:
the input of the bench row "a packing written by LAMMPS" (docs/performance.md, issue 15).

    python3 docs/lammps_sediment.py runs/lammps-bed.data            # N = 18,699, 4 x 4 x 6 mm
    taichigran bench --from runs/lammps-bed.data --order as-is --vs-lammps

LAMMPS places N spheres at random in the box (``create_atoms random`` with an overlap check: ids
in insertion order, positions spatially random), lets them fall under gravity between the six
frictionless granular walls with the paper's pair and wall law (xmu = 0 for the fall, the
quickest to settle), and stops when the kinetic energy per sphere is below 1e-15 J (or after
--max-steps). The file is LAMMPS' own ``write_data``: its atoms are in LAMMPS' order (by id,
which after the fall is spatially random), nothing of taichigran touches them.
Needs the lammps and mpich wheels (the test extra).
"""

from __future__ import annotations

import argparse
import sys
import time

from taichigran.config import config_from_toml
from taichigran.io.lammps.run import _import_lammps


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("data_file")
    p.add_argument("--n", type=int, default=18699)
    p.add_argument("--box", default="0.004,0.004,0.006", help="Lx,Ly,Lz [m]")
    p.add_argument("--dt", type=float, default=2e-6)
    p.add_argument("--seed", type=int, default=4242)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--max-steps", type=int, default=400000)
    p.add_argument("--ke-per-sphere", type=float, default=1e-15, help="settled below this [J]")
    a = p.parse_args(argv)
    lx, ly, lz = (float(v) for v in a.box.split(","))
    cfg = config_from_toml("", "defaults")  # the paper's spheres, pair and wall law (docs/model.md)
    c, w, d, rho = cfg.contact, cfg.wall, cfg.particles.diameter, cfg.particles.density
    lmp = _import_lammps()(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    cmds = [
        "units si", "atom_style sphere", "atom_modify map array", "boundary f f f",
        "newton on", "comm_modify vel yes", f"package omp {a.threads}", "suffix omp",
        f"region box block 0 {lx} 0 {ly} 0 {lz}", "create_box 1 box",
        f"create_atoms 1 random {a.n} {a.seed} NULL overlap {d} maxtry 5000",
        f"set type 1 diameter {d}", f"set type 1 density {rho}",
        f"pair_style gran/hooke/history {c.kn} {c.kt} {c.gamma_n} {c.gamma_t} 0.0 {c.dampflag}",
        "pair_coeff * *", f"neighbor {cfg.skin} bin", "neigh_modify delay 0 every 1 check yes",
        f"timestep {a.dt}", "fix integrate all nve/sphere",
        f"fix gravity all gravity {cfg.gravity.g} vector 0 0 -1",
    ]
    law = f"hooke/history {w.kn} {w.kt} {w.gamma_n} {w.gamma_t} 0.0 {c.dampflag}"
    for name, plane in (("xlo", f"xplane 0 NULL"), ("xhi", f"xplane NULL {lx}"), ("ylo", "yplane 0 NULL"),
                        ("yhi", f"yplane NULL {ly}"), ("zlo", "zplane 0 NULL"), ("zhi", f"zplane NULL {lz}")):
        cmds.append(f"fix wall_{name} all wall/gran {law} {plane}")
    cmds += ["compute ke all ke", "thermo_style custom step c_ke", "thermo 1000"]
    for cmd in cmds:
        lmp.command(cmd)
    placed = lmp.get_natoms()
    if placed != a.n:
        print(f"lammps_sediment: LAMMPS placed {placed} of {a.n} spheres (box too full)", file=sys.stderr)
        return 2
    t0, steps = time.time(), 0
    while steps < a.max_steps:
        lmp.command("run 5000 pre no post no")
        steps += 5000
        ke = lmp.extract_compute("ke", 0, 0)  # global scalar [J]
        if steps >= 20000 and ke / a.n < a.ke_per_sphere:
            break
    lmp.command(f"write_data {a.data_file}")
    print(f"lammps_sediment: {a.n} spheres settled in {steps} steps ({steps * a.dt:g} s simulated, "
          f"{time.time() - t0:.0f} s wall), kinetic energy {ke / a.n:.2e} J per sphere -> {a.data_file}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
